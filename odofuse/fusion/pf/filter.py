"""A thin stateful particle filter over the functions of :mod:`odofuse.fusion.pf`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odofuse.errors import FusionError
from odofuse.fusion.pf.estimates import estimate_mean, position_spread
from odofuse.fusion.pf.resampling import get_resampler, resample_if_needed
from odofuse.fusion.pf.steps import (
    effective_sample_size,
    log_likelihood_gaussian,
    normalise_log_weights,
    predict,
)

__all__ = ["ParticleFilter"]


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
