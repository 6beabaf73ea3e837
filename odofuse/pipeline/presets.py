"""The config's presets as Python objects: what ``vo=<name>`` composes, for code that runs
outside a Hydra app (the online API, benchmarks, tests). The presets are written once, in
``conf/vo`` and ``conf/depth``; this module composes them."""

from __future__ import annotations

from collections.abc import Sequence

from odofuse.pipeline.vision_params import depth_params, vo_params
from odofuse.vision.depth import DepthParams
from odofuse.vision.vo import VoParams

__all__ = ["vision_preset"]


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
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from odofuse._resources import conf_dir
    from odofuse.pipeline.config import register_configs

    register_configs()
    args = [f"vo={vo}", *([f"depth={depth}"] if depth else []), *overrides]
    if GlobalHydra.instance().is_initialized():  # inside a Hydra app: its config folder
        cfg = compose("config", overrides=args)
    else:
        with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
            cfg = compose("config", overrides=args)
    node = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(node, dict)
    return vo_params(node["vo"]), depth_params(node["depth"])
