"""Artefact files: typed step outputs <-> ``tree.json`` + ``arrays.npz`` (no pickle).

A step returns a tree of frozen dataclasses (from ``odofuse.*`` modules only), dicts with
string keys, lists/tuples, numpy arrays and JSON scalars. :func:`save_artefact` stores the
arrays in one ``.npz`` and the structure in JSON; :func:`load_artefact` rebuilds the same
objects (their ``__post_init__`` validation runs again).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.errors import CacheError

__all__ = ["save_artefact", "load_artefact", "ARRAYS_FILE", "TREE_FILE"]

ARRAYS_FILE = "arrays.npz"
TREE_FILE = "tree.json"
_ALLOWED_PREFIX = "odofuse."


def _encode(obj: Any, arrays: dict[str, np.ndarray]) -> Any:
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else {"__float__": repr(f)}
    if isinstance(obj, Path):
        return {"__path__": str(obj)}
    if isinstance(obj, np.ndarray):
        name = f"a{len(arrays)}"
        arrays[name] = obj
        return {"__array__": name}
    if isinstance(obj, bytes):
        name = f"a{len(arrays)}"
        arrays[name] = np.frombuffer(obj, dtype=np.uint8)
        return {"__bytes__": name}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = type(obj)
        if not cls.__module__.startswith(_ALLOWED_PREFIX):
            raise CacheError(f"cannot store dataclass {cls.__module__}.{cls.__qualname__}")
        fields = {f.name: _encode(getattr(obj, f.name), arrays)
                  for f in dataclasses.fields(obj) if f.init}
        return {"__dataclass__": f"{cls.__module__}:{cls.__qualname__}", "fields": fields}
    if isinstance(obj, dict):
        if not all(isinstance(k, str) for k in obj):
            raise CacheError("artefact dicts need string keys")
        return {"__dict__": {k: _encode(v, arrays) for k, v in obj.items()}}
    if isinstance(obj, tuple):
        return {"__tuple__": [_encode(v, arrays) for v in obj]}
    if isinstance(obj, list):
        return [_encode(v, arrays) for v in obj]
    if isinstance(obj, (frozenset, set)):
        return {"__frozenset__": sorted(_encode(v, arrays) for v in obj)}
    raise CacheError(f"cannot store a {type(obj).__name__} in an artefact")


def _import_class(path: str) -> type:
    module, _, qualname = path.partition(":")
    if not module.startswith(_ALLOWED_PREFIX):
        raise CacheError(f"refusing to build {path}: not an odofuse type")
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def _decode(node: Any, arrays: Any) -> Any:
    if isinstance(node, list):
        return [_decode(v, arrays) for v in node]
    if not isinstance(node, dict):
        return node
    if "__array__" in node:
        return arrays[node["__array__"]]
    if "__bytes__" in node:
        return arrays[node["__bytes__"]].tobytes()
    if "__float__" in node:
        return float(node["__float__"])
    if "__path__" in node:
        return Path(node["__path__"])
    if "__tuple__" in node:
        return tuple(_decode(v, arrays) for v in node["__tuple__"])
    if "__frozenset__" in node:
        return frozenset(_decode(v, arrays) for v in node["__frozenset__"])
    if "__dict__" in node:
        return {k: _decode(v, arrays) for k, v in node["__dict__"].items()}
    if "__dataclass__" in node:
        cls = _import_class(node["__dataclass__"])
        return cls(**{k: _decode(v, arrays) for k, v in node["fields"].items()})
    raise CacheError(f"unknown artefact node {sorted(node)}")


def save_artefact(folder: Path, obj: Any, compress: bool = False) -> list[Path]:
    """Write ``obj`` into ``folder`` (which must exist); returns the files written."""
    arrays: dict[str, np.ndarray] = {}
    tree = _encode(obj, arrays)
    tree_path = folder / TREE_FILE
    tree_path.write_text(json.dumps(tree, indent=1))  # insertion order kept: dict order matters
    arrays_path = folder / ARRAYS_FILE
    with open(arrays_path, "wb") as fh:
        (np.savez_compressed if compress else np.savez)(fh, **arrays)
    return [tree_path, arrays_path]


def load_artefact(folder: Path) -> Any:
    """Inverse of :func:`save_artefact`."""
    try:
        tree = json.loads((folder / TREE_FILE).read_text())
        with np.load(folder / ARRAYS_FILE, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, json.JSONDecodeError) as exc:
        raise CacheError(f"{folder}: unreadable artefact: {exc}") from exc
    return _decode(tree, arrays)
