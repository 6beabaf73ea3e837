"""Resampling schemes (systematic, stratified, residual, multinomial) and the ESS-triggered
resampling of a particle cloud."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from odofuse.errors import ConfigError, FusionError
from odofuse.fusion.pf.backend import compiled_kernels, is_c_float
from odofuse.fusion.pf.steps import effective_sample_size

__all__ = ["RESAMPLERS", "Resampler", "get_resampler", "multinomial_resample",
           "resample_if_needed", "residual_resample", "stratified_resample",
           "systematic_resample"]


def _cumsum(weights: np.ndarray) -> np.ndarray:
    c = np.cumsum(weights)
    c /= c[-1]
    c[-1] = 1.0  # guard against round-off: every position < 1 finds an index
    return c


def _bad_weights(weights: np.ndarray) -> FusionError:
    return FusionError(f"resampling: the {len(weights)} weights must sum to a finite number "
                       f"> 0, got {np.sum(weights)}")


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Systematic resampling: one uniform offset, N evenly spaced positions. (N,) indexes."""
    n = len(weights)
    u = rng.random()
    kernels = compiled_kernels()
    if kernels is not None:
        idx = np.empty(n, dtype=np.int64)
        if not kernels.systematic_into(np.ascontiguousarray(weights, dtype=float), u, idx):
            raise _bad_weights(weights)
        return idx
    # Particle i takes the positions (u + j) / n in [c[i-1], c[i]), i.e. the integers j in
    # [b[i-1], b[i]) with b = ceil(c n - u); position j takes #{i : b[i] <= j}: a count and
    # a cumulative sum in O(N) instead of a binary search per position (the same result as
    # searchsorted(side="right")).
    c = np.cumsum(weights)
    if not (n and np.isfinite(c[-1]) and c[-1] > 0):
        raise _bad_weights(weights)
    c *= n / c[-1]  # the cumulative sum scaled to [0, n] in one pass
    c -= u
    np.ceil(c, out=c)
    np.clip(c, 0, n, out=c)
    bounds = c[:-1].astype(np.int64)  # b[n-1] = n counts for no position
    return np.cumsum(np.bincount(bounds, minlength=n + 1)[:n])


def stratified_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Stratified resampling: one uniform draw in each of N equal strata. (N,) indexes."""
    n = len(weights)
    positions = (rng.random(n) + np.arange(n)) / n
    return np.searchsorted(_cumsum(weights), positions, side="right")


def multinomial_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Multinomial resampling: N independent draws from the weights. (N,) indexes."""
    n = len(weights)
    return np.searchsorted(_cumsum(weights), rng.random(n), side="right")


def residual_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Residual resampling: ``floor(N w)`` deterministic copies, the rest multinomial.

    Returns (N,) indexes (sorted for the deterministic part).
    """
    w = np.asarray(weights, dtype=float)
    n = len(w)
    copies = np.floor(n * w).astype(np.int64)
    det = np.repeat(np.arange(n), copies)
    k = n - len(det)
    if k == 0:
        return det
    residual = n * w - copies
    rest = np.searchsorted(_cumsum(residual), rng.random(k), side="right")
    return np.concatenate([det, rest])


Resampler = Callable[[np.ndarray, np.random.Generator], np.ndarray]
RESAMPLERS: dict[str, Resampler] = {
    "systematic": systematic_resample,
    "stratified": stratified_resample,
    "residual": residual_resample,
    "multinomial": multinomial_resample,
}


def get_resampler(name: str) -> Resampler:
    """Resampling function by name; :class:`ConfigError` listing the choices otherwise."""
    try:
        return RESAMPLERS[name]
    except KeyError:
        raise ConfigError(f"resampling: unknown scheme {name!r}; choose one of "
                          f"{sorted(RESAMPLERS)}") from None


def resample_if_needed(
    particles: np.ndarray,
    weights: np.ndarray,
    rng: np.random.Generator,
    method: str = "systematic",
    ess_threshold: float = 1.0,
    out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Resample when ``ESS < ess_threshold * N`` (``ess_threshold >= 1`` always resamples).

    ``out``: an optional (N, D) buffer for the resampled particles, not overlapping
    ``particles`` (unused when nothing is resampled).

    Returns
    -------
    (particles, weights, resampled): new (N, D) particles (``out`` when given and
    resampled) and (N,) weights (uniform after a resampling), and whether it happened.
    """
    n = len(weights)
    if len(particles) != n:
        raise FusionError(f"resample_if_needed: {len(particles)} particles, {n} weights")
    if ess_threshold < 1.0 and effective_sample_size(weights) >= ess_threshold * n:
        return particles, weights, False
    resampler = get_resampler(method)
    if out is not None and (out.shape != particles.shape
                            or np.may_share_memory(out, particles)):
        raise FusionError(f"resample_if_needed: out must be a {particles.shape} array not "
                          f"overlapping particles, got {out.shape}")
    kernels = compiled_kernels()
    if (resampler is systematic_resample and kernels is not None and particles.ndim == 2
            and is_c_float(particles) and (out is None or is_c_float(out))):
        out = np.empty(particles.shape) if out is None else out
        if not kernels.systematic_gather(np.ascontiguousarray(weights, dtype=float),
                                         rng.random(), particles, out):  # indexes + copy
            raise _bad_weights(weights)
        return out, np.full(n, 1.0 / n), True
    idx = resampler(weights, rng)
    # mode="clip": the indexes are valid, and "raise" would buffer the output once more
    return np.take(particles, idx, axis=0, out=out, mode="clip"), np.full(n, 1.0 / n), True
