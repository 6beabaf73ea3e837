"""Compiled (numba) kernels of the particle-filter core, bit-equal to its numpy code.

Imported lazily by :mod:`odofuse.fusion.pf` when numba is installed (extra ``fast``). Each
kernel performs the same IEEE-754 operations in the same order as the numpy code it
replaces (no ``fastmath``, no reassociation, sequential sums exactly like ``np.cumsum``), and
draws its normals from the caller's ``numpy.random.Generator`` through numba's port of
NumPy's ziggurat, which reads the same bit stream: both back-ends give bit-identical
particles, indexes and generator states (``tests/fusion/test_pf.py``). Where the time goes:
NumPy's ``Generator.standard_normal`` filling an array is slower than the same ziggurat
called element by element from compiled code, and the systematic resampler's cumulative
sum, bounds and counts become two plain loops; ``benchmarks/bench_fusion.py`` measures both
back-ends function by function.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np

_F = TypeVar("_F", bound=Callable[..., Any])

__all__ = ["predict_into", "log_likelihood_into", "systematic_into", "systematic_gather"]


def _jit(fn: _F) -> _F:
    """Compile lazily, caching the machine code beside the module (or in numba's user-wide
    cache folder); without any writable cache folder, compile once per process instead."""
    try:
        return cast(_F, numba.njit(cache=True, nogil=True)(fn))
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return cast(_F, numba.njit(nogil=True)(fn))


@_jit
def predict_into(rng: np.random.Generator, particles: np.ndarray, std: np.ndarray,
                 motion: np.ndarray, out: np.ndarray) -> None:
    """``out = (N(0, 1) * std + particles) + motion`` with normals drawn in C order.

    particles, out : (N, D); std : (D,); motion : (N, D), or (1, D) for all particles.
    """
    n, d = particles.shape
    per_particle = motion.shape[0] > 1
    for i in range(n):
        mi = i if per_particle else 0
        for j in range(d):
            out[i, j] = (rng.standard_normal() * std[j] + particles[i, j]) + motion[mi, j]


@_jit
def log_likelihood_into(particles: np.ndarray, cols: np.ndarray, z: np.ndarray,
                        inv_sig: np.ndarray, const: float, out: np.ndarray) -> None:
    """``out[i] = const - 0.5 * sum_k ((particles[i, cols[k]] - z[k]) * inv_sig[k])^2``.

    Accumulated column by column (k in order), as the numpy code does.
    """
    n = particles.shape[0]
    for k in range(cols.shape[0]):
        j, zk, sk = cols[k], z[k], inv_sig[k]
        if k == 0:
            for i in range(n):
                r = (particles[i, j] - zk) * sk
                out[i] = r * r
        else:
            for i in range(n):
                r = (particles[i, j] - zk) * sk
                out[i] += r * r
    for i in range(n):
        out[i] = const - 0.5 * out[i]


@_jit
def _systematic_counts(weights: np.ndarray, u: float) -> np.ndarray:
    """(N + 1,) counts of the particles' upper bounds ``b[i] = clip(ceil(c[i] - u), 0, N)``
    for i < N - 1, with c the cumulative sum of the weights scaled to end at N; an empty
    array when the sum is not finite and > 0 (nothing to resample from)."""
    n = weights.shape[0]
    c = np.empty(n)
    total = 0.0
    for i in range(n):
        total += weights[i]
        c[i] = total
    counts = np.zeros(n + 1, dtype=np.int64)
    if not (np.isfinite(total) and total > 0.0):
        return counts[:0]
    scale = n / total
    for i in range(n - 1):
        b = np.ceil(c[i] * scale - u)
        if not b >= 0.0:  # also a NaN from a negative or NaN weight: never out of bounds
            b = 0.0
        elif b > n:
            b = float(n)
        counts[int(b)] += 1
    return counts


@_jit
def systematic_into(weights: np.ndarray, u: float, idx: np.ndarray) -> bool:
    """Systematic resampling indexes into ``idx`` (N,) for the offset ``u`` in [0, 1).

    Position j takes the particle ``#{i : b[i] <= j}`` (see :func:`_systematic_counts`):
    the same operations as the numpy code. False (``idx`` untouched) for weights that do
    not sum to a finite positive number.
    """
    counts = _systematic_counts(weights, u)
    if counts.shape[0] == 0:
        return False
    k = 0
    for j in range(weights.shape[0]):
        k += counts[j]
        idx[j] = k
    return True


@_jit
def systematic_gather(weights: np.ndarray, u: float, particles: np.ndarray,
                      out: np.ndarray) -> bool:
    """``out = particles[idx]`` for the indexes of :func:`systematic_into`, in one pass.

    particles, out : (N, D) with N = len(weights). False as :func:`systematic_into`.
    """
    counts = _systematic_counts(weights, u)
    if counts.shape[0] == 0:
        return False
    k = 0
    for j in range(weights.shape[0]):
        k += counts[j]
        for d in range(particles.shape[1]):
            out[j, d] = particles[k, d]
    return True
