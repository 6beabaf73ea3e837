"""Keep freed memory at the top of glibc's heap instead of handing it back at once.

The renderer and the VO allocate and free arrays of a few MiB per frame. glibc's malloc
returns the top of its heap to the kernel whenever more than its trim threshold (about
twice the largest recently freed block) lies free there, so the next frame faults the
same pages in again, each zeroed by the kernel. On the 2-core VMs this project runs on
that system time was 38 % of a rendered stereo frame's wall time (0.038 of 0.099 s;
with the pad 0.057 s, 1.76x faster: ``benchmarks/bench_synthetic.py`` prints both).
``M_TOP_PAD`` makes every trim keep ``pad_mib`` MiB, so the same pages are reused: a
bounded, per-process memory cost.
Elsewhere (macOS, musl, Windows) nothing is changed.
"""

from __future__ import annotations

import ctypes
import sys

__all__ = ["keep_heap_pad", "HEAP_PAD_MIB", "DEFAULT_TOP_PAD_MIB"]

HEAP_PAD_MIB = 256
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
