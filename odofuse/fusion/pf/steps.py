"""The particle filter's predict and update steps as pure, vectorised functions.

:func:`predict` (additive motion model), :func:`log_likelihood_gaussian` (diagonal Gaussian
measurement), :func:`normalise_log_weights` and :func:`effective_sample_size`. ``out=``
arguments let a filter reuse its buffers.
"""

from __future__ import annotations

import numpy as np

from odofuse.errors import FusionError
from odofuse.fusion.pf.backend import compiled_kernels, is_c_float

__all__ = ["effective_sample_size", "log_likelihood_gaussian", "normalise_log_weights",
           "predict"]


_ALL_COLUMNS: dict[int, np.ndarray] = {}


def _all_columns(d: int) -> np.ndarray:
    """Read-only ``np.arange(d)`` shared between calls."""
    cols = _ALL_COLUMNS.get(d)
    if cols is None:
        cols = _ALL_COLUMNS.setdefault(d, np.arange(d))
        cols.setflags(write=False)
    return cols


def _columns(op: np.ufunc, a: np.ndarray, v: np.ndarray) -> None:
    """``a = op(a, v)`` in place for (N, D) ``a`` and (D,) ``v``, one column at a time: a
    broadcast over a short last axis runs numpy's inner loop D elements at a time."""
    if a.shape[1] > 8:
        op(a, v, out=a)
        return
    for j in range(a.shape[1]):
        col = a[:, j]
        op(col, v[j], out=col)


def predict(
    particles: np.ndarray,
    motion: np.ndarray,
    noise_std: float | np.ndarray,
    rng: np.random.Generator,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Additive motion model ``x' = x + motion + N(0, diag(noise_std^2))``.

    Parameters
    ----------
    particles : (N, D) states.
    motion : (D,) common increment or (N, D) per-particle increments (same units as x).
    noise_std : scalar or (D,) process-noise std per dimension; all zeros draws nothing.
    rng : random generator (N x D standard normals drawn in C order).
    out : optional (N, D) C-contiguous float64 buffer for the result, not overlapping
        ``particles``.

    Returns
    -------
    (N, D) new particles (the input is not modified): ``out`` when given.
    """
    d = particles.shape[1]
    scalar = np.ndim(noise_std) == 0
    std = np.full(d, float(noise_std)) if scalar else np.asarray(noise_std, dtype=float)
    if std.shape != (d,):
        std = np.ascontiguousarray(np.broadcast_to(std, (d,)))
    if not (std > 0).any():
        return np.add(particles, motion, out=out)
    if out is None:
        out = np.empty(particles.shape)
    elif out.shape != particles.shape or np.may_share_memory(out, particles):
        raise FusionError(f"predict: out must be a {particles.shape} array not overlapping "
                          f"particles, got {out.shape}")
    motion = np.asarray(motion, dtype=float)
    if motion.ndim == 0:
        motion = np.full(d, float(motion))
    if motion.shape not in ((d,), (1, d), particles.shape):
        raise FusionError(f"predict: motion must be ({d},) or {particles.shape}, got "
                          f"{motion.shape}")
    kernels = compiled_kernels()
    if kernels is not None and is_c_float(particles, out):
        with rng.bit_generator.lock:  # as numpy's own fills do: safe to share between threads
            kernels.predict_into(rng, particles, std, motion.reshape(-1, d), out)
        return out
    rng.standard_normal(out=out)
    if scalar:
        out *= std[0]  # a scalar multiplies faster
    else:
        _columns(np.multiply, out, std)
    out += particles
    if motion.ndim == 1 or len(motion) == 1:
        _columns(np.add, out, motion.reshape(d))
    else:
        out += motion
    return out


def log_likelihood_gaussian(
    particles: np.ndarray, z: np.ndarray, sigma: float | np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Log of an isotropic/diagonal Gaussian likelihood ``N(z; x, diag(sigma^2))`` per particle.

    Parameters
    ----------
    particles : (N, D) predicted measurements (the state itself, for a direct observation).
    z : (D,) measurement; NaN components are ignored.
    sigma : scalar or (D,) measurement std, > 0.
    out : optional (N,) float64 buffer for the result.

    Returns
    -------
    (N,) log-likelihoods (including the normalising constant): ``out`` when given.
    """
    z = np.asarray(z, dtype=float)
    use = np.isfinite(z)
    if out is None:
        out = np.empty(len(particles))
    elif out.shape != (len(particles),):
        raise FusionError(f"log_likelihood_gaussian: out must be ({len(particles)},), got "
                          f"{out.shape}")
    if use.all():
        cols, z_use = _all_columns(len(z)), z
    else:
        cols, z_use = np.flatnonzero(use), z[use]
    if np.ndim(sigma) == 0:
        sig = np.full(len(cols), float(sigma))
    else:
        sig = np.broadcast_to(np.asarray(sigma, dtype=float), z.shape)[cols]
    if not (sig > 0).all():
        raise FusionError(f"log_likelihood_gaussian: sigma must be > 0, got {sigma}")
    if len(cols) == 0:
        out.fill(0.0)
        return out
    const = -0.5 * len(cols) * np.log(2.0 * np.pi) - np.log(sig).sum()
    inv_sig = 1.0 / sig
    kernels = compiled_kernels()
    if kernels is not None and is_c_float(particles, out):
        kernels.log_likelihood_into(particles, cols, z_use, inv_sig, float(const), out)
        return out
    # const - 0.5 * sum_k ((x_k - z_k) / sigma_k)^2, accumulated column by column (a
    # product with 1 / sigma_k: a division costs several multiplications)
    scratch = np.empty(len(particles))
    for k, j in enumerate(cols):
        r = out if k == 0 else scratch
        np.subtract(particles[:, j], z_use[k], out=r)
        r *= inv_sig[k]
        np.multiply(r, r, out=r)
        if k:
            out += r
    out *= -0.5
    out += const
    return out


def normalise_log_weights(log_w: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Normalised weights ``exp(log_w) / sum`` computed stably (max shift).

    Returns uniform weights when every entry is ``-inf``/NaN (a fully degenerate update: the
    filter keeps its prior rather than dying; callers may count such events). ``out``: an
    optional (N,) float64 buffer for the result (it may be ``log_w`` itself).
    """
    log_w = np.asarray(log_w, dtype=float)
    top = log_w.max()
    if np.isfinite(top):  # fast path: no NaN, at least one finite entry
        w = np.subtract(log_w, top, out=out)
        np.exp(w, out=w)
        total = w.sum()
        if np.isfinite(total):
            w /= total
            return w
    finite = np.isfinite(log_w)
    if not np.any(finite):
        w = np.full(len(log_w), 1.0 / len(log_w))
    else:
        w = np.exp(np.where(finite, log_w - log_w[finite].max(), -np.inf))
        w /= w.sum()
    if out is None:
        return w
    out[...] = w
    return out


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish's effective sample size ``1 / sum(w^2)`` of normalised weights."""
    w = np.asarray(weights, dtype=float)
    return float(1.0 / np.dot(w, w))
