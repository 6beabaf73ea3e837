"""Structured-config schemas, registered in Hydra's ConfigStore.

The parameters of each library function are defined once, as a frozen dataclass next to
the function (``DepthParams``, ``VoParams``, ``ImuParams``, ``GpsParams`` ...). This module
derives an OmegaConf schema from each of them (:func:`schema_of`), so a config file or
override with a wrong key or type fails at compose time with Hydra's own message, and
:func:`to_params` turns a composed subtree back into the library dataclass.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union  # noqa: UP035 (OmegaConf needs these)

__all__ = ["schema_of", "to_params"]

_SCHEMAS: dict[type, type] = {}


def _convert_type(tp: Any) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp in (int, float, str, bool, Any):
        return tp
    if origin is typing.Literal:
        return type(args[0])
    if origin in (Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            return Optional[_convert_type(rest[0])]  # noqa: UP045
        return Any
    if origin in (tuple, list, typing.Sequence) or tp in (tuple, list):
        inner = [a for a in args if a is not Ellipsis]
        if len(set(inner)) == 1:
            item = _convert_type(inner[0])
            # OmegaConf refuses ints in nested float lists ([[40, 60]]): leave those untyped,
            # the library dataclass validates them (to_params)
            return List[Any] if typing.get_origin(item) is list else List[item]  # noqa: UP006
        return List[Any]  # noqa: UP006
    if origin in (dict, typing.Mapping) or tp is dict:
        return Dict[str, Any]  # noqa: UP006
    if dataclasses.is_dataclass(tp):
        return schema_of(tp)
    return Any


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return dataclasses.MISSING
    return _plain(value)


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return schema_of(type(value))(**{
            f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init})
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, frozenset):
        return sorted(value)
    return value


def schema_of(params_cls: type) -> type:
    """A mutable, OmegaConf-compatible dataclass with the fields of ``params_cls``."""
    if params_cls in _SCHEMAS:
        return _SCHEMAS[params_cls]
    hints = typing.get_type_hints(params_cls)
    fields = []
    for f in dataclasses.fields(params_cls):
        if not f.init:
            continue
        default = _default(f)
        tp = _convert_type(hints[f.name])
        if default is dataclasses.MISSING:
            fields.append((f.name, tp))
        elif isinstance(default, (list, dict)) or dataclasses.is_dataclass(default):
            fields.append((f.name, tp, field(default_factory=lambda d=default: _copy(d))))
        else:
            fields.append((f.name, tp, field(default=default)))
    schema = dataclasses.make_dataclass(f"{params_cls.__name__}Conf", fields)
    schema.__doc__ = f"Config schema derived from {params_cls.__module__}.{params_cls.__name__}."
    _SCHEMAS[params_cls] = schema
    return schema


def _copy(d: Any) -> Any:
    import copy

    return copy.deepcopy(d)


def to_params(params_cls: type, values: dict[str, Any]) -> Any:
    """Build ``params_cls`` from a plain dict (lists become tuples where the type says so)."""
    hints = typing.get_type_hints(params_cls)
    kwargs = {}
    for f in dataclasses.fields(params_cls):
        if f.name in values and f.init:
            kwargs[f.name] = _coerce(hints[f.name], values[f.name])
    return params_cls(**kwargs)


def _coerce(tp: Any, value: Any) -> Any:
    if value is None:
        return None
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        return _coerce(rest[0], value) if len(rest) == 1 else value
    if dataclasses.is_dataclass(tp) and isinstance(value, dict):
        return to_params(tp, value)
    if origin is tuple or tp is tuple:
        inner = [a for a in args if a is not Ellipsis] or [Any]
        if len(inner) == 1 or Ellipsis in args:
            return tuple(_coerce(inner[0], v) for v in value)
        return tuple(_coerce(t, v) for t, v in zip(inner, value))
    if origin is frozenset:
        return frozenset(value)
    if origin is list:
        return [_coerce(args[0] if args else Any, v) for v in value]
    return value


@dataclass
class PathsConf:
    """Folders. ``output_dir`` holds run folders and, by default, the shared cache."""

    output_dir: str = "outputs"
    cache_dir: str = "outputs/cache"


@dataclass
class RuntimeConf:
    """Execution settings that never change results (not part of any cache key)."""

    threads: Optional[int] = None  # noqa: UP045 - None: every core alone, shared in a sweep
    progress: bool = True


@dataclass
class ExperimentConf:
    name: str = "default"
    description: str = ""


@dataclass
class SensorsConf:
    """The sensor set of the run: any of vision, imu, gps."""

    name: str = "vision_imu_gps"
    use: List[str] = field(default_factory=lambda: ["vision", "imu", "gps"])  # noqa: UP006


@dataclass
class EvalConf:
    """``mode=evaluate``: score any trajectory file against a reference."""

    estimate: Optional[str] = None  # noqa: UP045
    reference: Optional[str] = None  # noqa: UP045
    format: str = "auto"  # auto (detected from the files), kitti or tum
    align: str = "se3"


@dataclass
class CacheConf:
    """``mode=cache``: show the cache (``paths.cache_dir``) per step, and prune it.

    ``prune_gb``: keep at most this many GB, removing the least recently used entries
    first; ``prune_days``: remove every entry not used for this many days; ``dry_run``:
    only say what would be removed. An entry a running job holds is never removed.
    """

    prune_gb: Optional[float] = None  # noqa: UP045
    prune_days: Optional[float] = None  # noqa: UP045
    dry_run: bool = False


@dataclass
class ReportConf:
    """Report rendering; ``run_dir`` is the folder ``mode=report`` rebuilds."""

    plots: bool = True
    html: bool = True
    run_dir: Optional[str] = None  # noqa: UP045
