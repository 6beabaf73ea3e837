"""Which implementation runs the particle filter's hot functions: numba kernels or numpy.

The compiled kernels (:mod:`odofuse.fusion.pf._numba`) are imported on first use when numba
is installed (extra ``fast``); both give bit-identical results for the same seed, so the
choice (:func:`set_backend`) is a speed switch only.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from odofuse.errors import ConfigError

__all__ = ["BACKENDS", "backend", "compiled_kernels", "is_c_float", "set_backend"]


BACKENDS = ("auto", "numpy", "numba")
_backend = "auto"
_loaded: list[ModuleType | None] = []  # the compiled kernels once imported (None: no numba)


def set_backend(name: str) -> str:
    """Choose the implementation of the hot functions; returns the previous choice.

    ``"auto"`` (default): the numba kernels when numba is installed, numpy otherwise;
    ``"numpy"``; ``"numba"`` (:class:`ConfigError` when numba is missing). Every choice gives
    bit-identical results, so this is a speed switch only.
    """
    global _backend
    if name not in BACKENDS:
        raise ConfigError(f"set_backend: unknown backend {name!r}; choose one of {BACKENDS}")
    previous, _backend = _backend, name
    if name == "numba" and compiled_kernels() is None:
        _backend = previous
        raise ConfigError("set_backend: 'numba' needs numba (pip install odofuse[fast])")
    return previous


def backend() -> str:
    """The implementation in use: ``"numba"`` or ``"numpy"``."""
    return "numpy" if compiled_kernels() is None else "numba"


def compiled_kernels() -> ModuleType | None:
    """The compiled kernels module, or None for numpy (imported on first use: numba's import
    and compilation cost nothing to a run that never filters)."""
    if _backend == "numpy":
        return None
    if not _loaded:
        try:
            from odofuse.fusion.pf import _numba
        except ImportError:  # numba not installed
            _loaded.append(None)
        else:
            _loaded.append(_numba)
    return _loaded[0]


def is_c_float(*arrays: np.ndarray) -> bool:
    """Whether every array is C-contiguous float64 (what the compiled kernels take)."""
    return all(a.dtype == np.float64 and a.flags.c_contiguous for a in arrays)
