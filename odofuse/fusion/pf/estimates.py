"""Estimates from a weighted particle cloud: mean (circular on angle dimensions), rotation
mean on SO(3) and spread."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["estimate_mean", "estimate_rotation_mean", "position_spread"]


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
