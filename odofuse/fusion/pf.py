"""Particle filter core: pure, vectorised functions plus a thin :class:`ParticleFilter` class.

Particles are an ``(N, D)`` float array, weights an ``(N,)`` array summing to one. Every
stochastic function takes a ``numpy.random.Generator``. Following filterpy's design the class
only holds state and calls the functions, so both give identical results step by step
(``tests/fusion/test_pf.py``).

The hot functions (:func:`predict`, :func:`log_likelihood_gaussian`, the systematic
resampler) run compiled kernels (:mod:`odofuse.fusion._pf_numba`) when numba is installed
(extra ``fast``) and numpy otherwise; both give bit-identical results for the same seed
(:func:`set_backend` picks one). Their ``out=`` arguments let a filter reuse its buffers.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from types import ModuleType

import numpy as np

from odofuse.errors import ConfigError, FusionError

__all__ = [
    "set_backend",
    "backend",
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
    if name == "numba" and _kernels() is None:
        _backend = previous
        raise ConfigError("set_backend: 'numba' needs numba (pip install odofuse[fast])")
    return previous


def backend() -> str:
    """The implementation in use: ``"numba"`` or ``"numpy"``."""
    return "numpy" if _kernels() is None else "numba"


def _kernels() -> ModuleType | None:
    """The compiled kernels module, or None for numpy (imported on first use: numba's import
    and compilation cost nothing to a run that never filters)."""
    if _backend == "numpy":
        return None
    if not _loaded:
        try:
            from odofuse.fusion import _pf_numba
        except ImportError:  # numba not installed
            _loaded.append(None)
        else:
            _loaded.append(_pf_numba)
    return _loaded[0]


def _is_c_float(*arrays: np.ndarray) -> bool:
    return all(a.dtype == np.float64 and a.flags.c_contiguous for a in arrays)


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
    kernels = _kernels()
    if kernels is not None and _is_c_float(particles, out):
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
    kernels = _kernels()
    if kernels is not None and _is_c_float(particles, out):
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
    kernels = _kernels()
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
    kernels = _kernels()
    if (resampler is systematic_resample and kernels is not None and particles.ndim == 2
            and _is_c_float(particles) and (out is None or _is_c_float(out))):
        out = np.empty(particles.shape) if out is None else out
        if not kernels.systematic_gather(np.ascontiguousarray(weights, dtype=float),
                                         rng.random(), particles, out):  # indexes + copy
            raise _bad_weights(weights)
        return out, np.full(n, 1.0 / n), True
    idx = resampler(weights, rng)
    # mode="clip": the indexes are valid, and "raise" would buffer the output once more
    return np.take(particles, idx, axis=0, out=out, mode="clip"), np.full(n, 1.0 / n), True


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
    from scipy.spatial.transform import Rotation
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

    The filter moves its particles between two buffers (``predict`` and ``resample`` write
    into the one not in use), so copy ``particles`` to keep it past the next step.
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
        self._spare = np.empty_like(self.particles)
        self._log_w = np.empty(len(self.particles))
        self.rng = rng
        get_resampler(resampling)
        self.resampling = resampling
        self.ess_threshold = ess_threshold
        self.angular_dims = tuple(angular_dims)
        self.n_resampled = 0

    def predict(self, motion: np.ndarray, noise_std: float | np.ndarray) -> None:
        """Move the particles (see :func:`predict`)."""
        moved = predict(self.particles, motion, noise_std, self.rng, out=self._spare)
        self.particles, self._spare = moved, self.particles

    def update(self, z: np.ndarray, sigma: float | np.ndarray) -> None:
        """Multiply the weights by the Gaussian likelihood of ``z`` (``sigma``: std)."""
        log_w = log_likelihood_gaussian(self.particles, z, sigma, out=self._log_w)
        log_w += np.log(self.weights)
        self.weights = normalise_log_weights(log_w)

    def resample(self) -> bool:
        """Resample if needed (see :func:`resample_if_needed`); returns whether it did."""
        parts, self.weights, done = resample_if_needed(
            self.particles, self.weights, self.rng, self.resampling, self.ess_threshold,
            out=self._spare)
        if done:
            self.particles, self._spare = parts, self.particles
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
