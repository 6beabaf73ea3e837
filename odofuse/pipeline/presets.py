"""The config's presets as Python objects: what ``vo=<name>`` or ``dataset=<name>``
composes, for code that runs outside a Hydra app (the online API, benchmarks, tests). The
presets are written once, in ``conf/vo``, ``conf/depth`` and ``conf/dataset``; this module
composes them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from odofuse.pipeline.vision_params import depth_params, vo_params
from odofuse.vision.depth import DepthParams
from odofuse.vision.vo import VoParams

if TYPE_CHECKING:
    from odofuse.sim.params import SyntheticParams

__all__ = ["vision_preset", "synthetic_preset"]


def _compose(overrides: Sequence[str]) -> dict[Any, Any]:
    """The resolved config with ``overrides``, as plain containers."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from odofuse._resources import conf_dir
    from odofuse.pipeline.config import register_configs

    register_configs()
    if GlobalHydra.instance().is_initialized():  # inside a Hydra app: its config folder
        cfg = compose("config", overrides=list(overrides))
    else:
        with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
            cfg = compose("config", overrides=list(overrides))
    node = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(node, dict)
    return node


def vision_preset(vo: str, depth: str | None = None,
                  overrides: Sequence[str] = ()) -> tuple[VoParams, DepthParams]:
    """The settings of the preset ``vo=<vo>`` (with the stereo it brings, or
    ``depth=<depth>``) as the config composes them, as Python objects.

    Parameters
    ----------
    vo : a ``conf/vo`` option (``"klt_f2f"``, ``"sift"``...).
    depth : a ``conf/depth`` option; None: the one the VO option brings.
    overrides : further Hydra overrides (``"vo.features.win_px=9"``).
    """
    node = _compose([f"vo={vo}", *([f"depth={depth}"] if depth else []), *overrides])
    return vo_params(node["vo"]), depth_params(node["depth"])


def synthetic_preset(dataset: str = "synthetic", overrides: Sequence[str] = ()
                     ) -> SyntheticParams:
    """The synthetic drive of ``dataset=<dataset>`` (``"synthetic"``, ``"synthetic_long"``,
    ``"synthetic_highway"``) as the config composes it, with further Hydra ``overrides``
    (``"dataset.synthetic.route.n_frames=40"``)."""
    from odofuse.pipeline.schema import to_params
    from odofuse.sim.params import SyntheticParams

    node = _compose([f"dataset={dataset}", *overrides])
    return to_params(SyntheticParams, node["dataset"]["synthetic"])
