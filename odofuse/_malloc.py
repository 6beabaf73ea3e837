"""Keep freed memory at the top of glibc's heap instead of handing it back at once.

The renderer and the VO allocate and free arrays of a few MiB per frame. glibc's malloc
returns the top of its heap to the kernel whenever more than its trim threshold (about
twice the largest recently freed block) lies free there, so the next frame faults the
same pages in again, each zeroed by the kernel. ``M_TOP_PAD`` makes every trim keep
``pad_mib`` MiB, so the same pages are reused: a bounded, per-process memory cost.
``benchmarks/bench_synthetic.py`` prints the rendering time with and without the pad.

This is a setting of a process, not of the library: importing :mod:`odofuse` leaves the
allocator as it is. A program's entry point sets it once, at start:
``python -m odofuse`` (:func:`odofuse.__main__.main`) calls :func:`keep_heap_pad_at_start`,
which also exports glibc's ``MALLOC_TOP_PAD_``, so the processes it starts (the synthetic
renderer's workers, a sweep's jobs) get the same pad from glibc when they start.
Elsewhere (macOS, musl, Windows) nothing is changed.
"""

from __future__ import annotations

import ctypes
import os
import sys

__all__ = [
    "DEFAULT_TOP_PAD_MIB",
    "ENV_VAR",
    "HEAP_PAD_MIB",
    "keep_heap_pad",
    "keep_heap_pad_at_start",
]

HEAP_PAD_MIB = 256
ENV_VAR = "MALLOC_TOP_PAD_"  # glibc reads it at a process's start (mallopt(3))
_M_TOP_PAD = -2  # from glibc's malloc.h
_applied: set[float] = set()
DEFAULT_TOP_PAD_MIB = 0.125  # glibc's own value (128 KiB)


def keep_heap_pad(pad_mib: float = HEAP_PAD_MIB) -> bool:
    """Set glibc's ``M_TOP_PAD`` to ``pad_mib`` MiB in this process (a repeat of the last
    value is free; :data:`DEFAULT_TOP_PAD_MIB` restores glibc's default).

    Returns
    -------
    bool : True when glibc accepted it, False where there is no glibc ``mallopt``.
    """
    if pad_mib in _applied:
        return True
    _applied.clear()
    if not sys.platform.startswith("linux"):
        return False
    try:
        # glibc's soname first: find_library may run ldconfig, a subprocess
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    if mallopt(_M_TOP_PAD, int(pad_mib * 2**20)) != 1:
        return False
    _applied.add(pad_mib)
    return True


def keep_heap_pad_at_start(pad_mib: float = HEAP_PAD_MIB) -> bool:
    """For a program's entry point: keep ``pad_mib`` MiB in this process
    (:func:`keep_heap_pad`) and in every process it starts later, through
    :data:`ENV_VAR` in ``os.environ``.

    A pad the user chose (``MALLOC_TOP_PAD_``, or ``glibc.malloc.top_pad`` in
    ``GLIBC_TUNABLES``) is left as it is: glibc applied it when this process started.

    Returns
    -------
    bool : True when this call set the pad, False when the user's pad stands or there is
    no glibc ``mallopt``.
    """
    if ENV_VAR in os.environ or "glibc.malloc.top_pad" in os.environ.get("GLIBC_TUNABLES", ""):
        return False
    if not keep_heap_pad(pad_mib):
        return False
    os.environ[ENV_VAR] = str(int(pad_mib * 2**20))
    return True
