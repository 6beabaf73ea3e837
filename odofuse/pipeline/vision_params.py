"""The ``depth`` and ``vo`` config groups: one schema per option, built from the registries.

``conf/depth/<name>.yaml`` selects the schema ``schema_<name>`` (Hydra's structured config
per group option), which holds ``method: <name>`` and that stereo method's settings only
(:data:`odofuse.vision.depth.DEPTH_METHODS`), so ``depth=sgbm depth.win_px=5`` fails at
compose time and the ``depth`` node, hence every key it enters, carries only what the
chosen method reads. ``vo`` is composed the same way of parts: ``vo.features``
(``vo/features=<detector>``, :data:`odofuse.vision.vo.FEATURES`, holding ``detector``),
``vo.refine`` (``vo/refine=<name>``, :data:`odofuse.vision.vo.REFINEMENTS`, holding
``method``), and the fixed parts ``vo.pnp`` and ``vo.points``. The presets
(``conf/vo/*.yaml``, ``conf/depth/*.yaml``) are the one definition of each;
:func:`vision_preset` builds one as Python objects.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import field, fields, make_dataclass
from typing import Any

from odofuse.errors import ConfigError
from odofuse.pipeline.schema import schema_of, to_params
from odofuse.vision.depth import DEPTH_METHODS, DepthParams
from odofuse.vision.vo import FEATURES, REFINEMENTS, PnpParams, PointParams, VoParams

__all__ = ["depth_params", "vo_params", "vision_schemas", "vo_schema"]


def _tagged(tag: str, name: str, cls: type, label: str) -> type:
    """``schema_of(cls)`` with a ``tag: name`` field first (a group option's schema)."""
    return make_dataclass(f"{label}Conf", [(tag, str, field(default=name))],
                          bases=(schema_of(cls),))


def vision_schemas() -> dict[tuple[str, str], type]:
    """``{(group, "schema_<name>"): dataclass}`` of every option of ``depth``,
    ``vo/features`` and ``vo/refine`` (ConfigStore nodes)."""
    out: dict[tuple[str, str], type] = {}
    for name, cls in DEPTH_METHODS.items():
        out["depth", f"schema_{name}"] = _tagged("method", name, cls, cls.__name__)
    for name, cls in FEATURES.items():
        out["vo/features", f"schema_{name}"] = _tagged("detector", name, cls, cls.__name__)
    for name, cls in REFINEMENTS.items():
        out["vo/refine", f"schema_{name}"] = _tagged("method", name, cls, cls.__name__)
    return out


def vo_schema() -> type:
    """The ``vo`` node's schema: the fixed parts typed, the optional ones (``features``,
    ``refine``) given by their group's option."""
    return make_dataclass("VoParamsConf", [
        ("features", Any, field(default=None)),
        ("pnp", schema_of(PnpParams), field(default_factory=schema_of(PnpParams))),
        ("refine", Any, field(default=None)),
        ("points", schema_of(PointParams), field(default_factory=schema_of(PointParams))),
    ])


def _option(node: Mapping[str, Any] | None, key: str, tag: str,
            registry: Mapping[str, type]) -> Any:
    """The settings of the option ``node`` names by ``tag``; an unknown option or a key the
    option does not read is a ConfigError naming ``key``."""
    if not node or node.get(tag) not in registry:
        got = None if not node else node.get(tag)
        raise ConfigError(f"{key}.{tag}: {got!r} is not one of {', '.join(registry)}")
    cls = registry[node[tag]]
    extra = sorted(set(node) - {f.name for f in fields(cls)} - {tag})
    if extra:
        raise ConfigError(f"{key}: {', '.join(extra)} not read by {key}.{tag}={node[tag]}")
    return to_params(cls, dict(node) if not isinstance(node, dict) else node)


def depth_params(node: Mapping[str, Any]) -> DepthParams:
    """Validate a composed ``depth`` node into its method's settings.

    Raises
    ------
    ConfigError
        Unknown method, or a bad setting (naming the key).
    """
    return _option(node, "depth", "method", DEPTH_METHODS)


def vo_params(node: Mapping[str, Any]) -> VoParams:
    """Validate a composed ``vo`` node into :class:`odofuse.vision.vo.VoParams`.

    Raises
    ------
    ConfigError
        Unknown detector or refinement, or a bad setting (naming the key).
    """
    return VoParams(features=_option(node.get("features"), "vo.features", "detector", FEATURES),
                    pnp=to_params(PnpParams, node.get("pnp") or {}),
                    refine=_option(node.get("refine"), "vo.refine", "method", REFINEMENTS),
                    points=to_params(PointParams, node.get("points") or {}))
