"""Particle filter core: pure, vectorised functions plus a thin :class:`ParticleFilter` class.

Particles are an ``(N, D)`` float array, weights an ``(N,)`` array summing to one. Every
stochastic function takes a ``numpy.random.Generator``. Following filterpy's design the class
only holds state and calls the functions, so both give identical results step by step
(``tests/fusion/test_pf.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from odofuse.errors import ConfigError, FusionError

__all__ = [
    "predict",
    "log_likelihood_gaussian",
    "normalise_log_weights",
    "effective_sample_size",
    "systematic_resample",
    "stratified_resample",
    "residual_resample",
    "multinomial_resample",
    "RESAMPLERS",
    "get_resampler",
    "resample_if_needed",
    "estimate_mean",
    "estimate_rotation_mean",
    "position_spread",
    "ParticleFilter",
]


def predict(
    particles: np.ndarray,
    motion: np.ndarray,
    noise_std: float | np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """Additive motion model ``x' = x + motion + N(0, diag(noise_std^2))``.

    Parameters
    ----------
    particles : (N, D) states.
    motion : (D,) common increment or (N, D) per-particle increments (same units as x).
    noise_std : scalar or (D,) process-noise std per dimension; all zeros draws nothing.
    rng : random generator.

    Returns
    -------
    (N, D) new particles (the input is not modified).
    """
    std = np.broadcast_to(np.asarray(noise_std, dtype=float), (particles.shape[1],))
    if not np.any(std > 0):
        return particles + motion
    out = rng.standard_normal(particles.shape)
    out *= std if np.ndim(noise_std) else float(std[0])  # a scalar multiplies faster
    out += particles
    out += motion
    return out


def log_likelihood_gaussian(
    particles: np.ndarray, z: np.ndarray, sigma: float | np.ndarray
) -> np.ndarray:
    """Log of an isotropic/diagonal Gaussian likelihood ``N(z; x, diag(sigma^2))`` per particle.

    Parameters
    ----------
    particles : (N, D) predicted measurements (the state itself, for a direct observation).
    z : (D,) measurement; NaN components are ignored.
    sigma : scalar or (D,) measurement std, > 0.

    Returns
    -------
    (N,) log-likelihoods (including the normalising constant).
    """
    z = np.asarray(z, dtype=float)
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), z.shape)
    use = np.isfinite(z)
    if np.any(sig[use] <= 0):
        raise FusionError(f"log_likelihood_gaussian: sigma must be > 0, got {sig}")
    if not np.any(use):
        return np.zeros(len(particles))
    const = -0.5 * use.sum() * np.log(2.0 * np.pi) - np.log(sig[use]).sum()
    if np.all(use):
        r = np.subtract(particles, z)
        if np.ndim(sigma) == 0:  # isotropic: scale the squared norm, one pass fewer
            np.square(r, out=r)
            out = r @ np.full(r.shape[1], -0.5 / float(sigma) ** 2)
            out += const
            return out
        r /= sig
    else:
        r = (particles[:, use] - z[use]) / sig[use]
    # squared norms by a matrix-vector product (BLAS) instead of einsum, in place
    np.square(r, out=r)
    out = r @ np.full(r.shape[1], -0.5)
    out += const
    return out


def normalise_log_weights(log_w: np.ndarray) -> np.ndarray:
    """Normalised weights ``exp(log_w) / sum`` computed stably (max shift).

    Returns uniform weights when every entry is ``-inf``/NaN (a fully degenerate update: the
    filter keeps its prior rather than dying; callers may count such events).
    """
    log_w = np.asarray(log_w, dtype=float)
    top = log_w.max()
    if np.isfinite(top):  # fast path: no NaN, at least one finite entry
        w = np.subtract(log_w, top)
        np.exp(w, out=w)
        total = w.sum()
        if np.isfinite(total):
            w /= total
            return w
    finite = np.isfinite(log_w)
    if not np.any(finite):
        return np.full(len(log_w), 1.0 / len(log_w))
    w = np.exp(np.where(finite, log_w - log_w[finite].max(), -np.inf))
    return w / w.sum()


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish's effective sample size ``1 / sum(w^2)`` of normalised weights."""
    w = np.asarray(weights, dtype=float)
    return float(1.0 / np.dot(w, w))


def _cumsum(weights: np.ndarray) -> np.ndarray:
    c = np.cumsum(weights)
    c /= c[-1]
    c[-1] = 1.0  # guard against round-off: every position < 1 finds an index
    return c


_ARANGE: dict[int, np.ndarray] = {}


def _arange(n: int) -> np.ndarray:
    """Read-only ``np.arange(n)`` shared between calls (filters resample the same N)."""
    a = _ARANGE.get(n)
    if a is None:
        if len(_ARANGE) > 16:
            _ARANGE.clear()
        a = np.arange(n)
        a.setflags(write=False)
        _ARANGE[n] = a
    return a


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Systematic resampling: one uniform offset, N evenly spaced positions. (N,) indexes."""
    n = len(weights)
    u = rng.random()
    # Particle i takes the positions (u + j) / n in [c[i-1], c[i]): count them in O(N)
    # instead of a binary search per position (same result as searchsorted(side="right")).
    c = np.cumsum(weights)
    c *= n / c[-1]  # the cumulative sum scaled to [0, n] in one pass
    c -= u
    np.ceil(c, out=c)
    np.clip(c, 0, n, out=c)
    below = c.astype(np.int64)
    below[-1] = n
    return np.repeat(_arange(n), np.diff(below, prepend=0))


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
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Resample when ``ESS < ess_threshold * N`` (``ess_threshold >= 1`` always resamples).

    Returns
    -------
    (particles, weights, resampled): new (N, D) particles and (N,) weights (uniform after a
    resampling), and whether it happened.
    """
    n = len(weights)
    if ess_threshold < 1.0 and effective_sample_size(weights) >= ess_threshold * n:
        return particles, weights, False
    idx = get_resampler(method)(weights, rng)
    return np.take(particles, idx, axis=0), np.full(n, 1.0 / n), True


def estimate_mean(
    particles: np.ndarray, weights: np.ndarray, angular_dims: Sequence[int] = ()
) -> np.ndarray:
    """Weighted mean of particles; dimensions in ``angular_dims`` use the circular mean.

    Parameters
    ----------
    particles : (N, D). weights : (N,) normalised. angular_dims : indexes of angle dims (rad).

    Returns
    -------
    (D,) estimate; angle dims wrapped to [-pi, pi).
    """
    mean = weights @ particles
    if len(angular_dims):
        a = particles[:, list(angular_dims)]
        mean[list(angular_dims)] = np.arctan2(weights @ np.sin(a), weights @ np.cos(a))
    return mean


def estimate_rotation_mean(R: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted chordal (quaternion) mean on SO(3) of (N, 3, 3) rotations -> (3, 3)."""
    return Rotation.from_matrix(R).mean(weights=weights).as_matrix()


def position_spread(particles: np.ndarray, weights: np.ndarray) -> float:
    """sqrt of the trace of the weighted covariance of (N, D) particles (same unit as x)."""
    mean = weights @ particles
    d = particles - mean
    return float(np.sqrt(weights @ np.einsum("ij,ij->i", d, d)))


class ParticleFilter:
    """Thin stateful wrapper over the functions of this module (additive, Gaussian).

    Parameters
    ----------
    particles : (N, D) initial particles. rng : random generator (owned by the caller).
    resampling : scheme name. ess_threshold : resample when ESS < threshold * N.
    angular_dims : angle dimensions for the estimate.
    """

    def __init__(
        self,
        particles: np.ndarray,
        rng: np.random.Generator,
        resampling: str = "systematic",
        ess_threshold: float = 1.0,
        angular_dims: Sequence[int] = (),
    ) -> None:
        self.particles = np.array(particles, dtype=float)
        if self.particles.ndim != 2 or len(self.particles) == 0:
            raise FusionError(f"ParticleFilter: particles must be (N, D), got "
                              f"{self.particles.shape}")
        self.weights = np.full(len(self.particles), 1.0 / len(self.particles))
        self.rng = rng
        get_resampler(resampling)
        self.resampling = resampling
        self.ess_threshold = ess_threshold
        self.angular_dims = tuple(angular_dims)
        self.n_resampled = 0

    def predict(self, motion: np.ndarray, noise_std: float | np.ndarray) -> None:
        """Move the particles (see :func:`predict`)."""
        self.particles = predict(self.particles, motion, noise_std, self.rng)

    def update(self, z: np.ndarray, sigma: float | np.ndarray) -> None:
        """Multiply the weights by the Gaussian likelihood of ``z`` (``sigma``: std)."""
        log_w = np.log(self.weights) + log_likelihood_gaussian(self.particles, z, sigma)
        self.weights = normalise_log_weights(log_w)

    def resample(self) -> bool:
        """Resample if needed (see :func:`resample_if_needed`); returns whether it did."""
        self.particles, self.weights, done = resample_if_needed(
            self.particles, self.weights, self.rng, self.resampling, self.ess_threshold)
        self.n_resampled += int(done)
        return done

    def estimate(self) -> np.ndarray:
        """(D,) weighted mean (circular on angular dims)."""
        return estimate_mean(self.particles, self.weights, self.angular_dims)

    @property
    def ess(self) -> float:
        """Effective sample size of the current weights."""
        return effective_sample_size(self.weights)

    def spread(self) -> float:
        """Cloud spread (see :func:`position_spread`)."""
        return position_spread(self.particles, self.weights)
