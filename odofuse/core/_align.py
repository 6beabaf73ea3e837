"""Umeyama alignment of point sets (pure numpy), as ``evo.core.geometry.umeyama_alignment``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.errors import OdofuseError

__all__ = ["Similarity", "umeyama"]


@dataclass(frozen=True)
class Similarity:
    """``p_ref = scale * R @ p_est + t``: the transform that maps the estimate onto the reference.

    Attributes
    ----------
    R : (3, 3) rotation. t_m : (3,) translation (m). scale : scale factor (1 for SE(3)).
    """

    R: np.ndarray
    t_m: np.ndarray
    scale: float = 1.0

    @property
    def T(self) -> np.ndarray:
        """(4, 4) rigid part ``[R | t]`` (the scale is applied to translations separately)."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, self.t_m
        return T

    def apply(self, T_world_body: np.ndarray) -> np.ndarray:
        """Align (N, 4, 4) poses: translations scaled first, then ``T @ pose`` (as evo does)."""
        T = np.array(T_world_body, dtype=float)
        T[:, :3, 3] *= self.scale
        return self.T @ T


def umeyama(x: np.ndarray, y: np.ndarray, with_scale: bool = False) -> Similarity:
    """Least-squares similarity (Umeyama 1991) with ``y ~ scale * R @ x + t``.

    Parameters
    ----------
    x, y : (N, 3) corresponding points (estimate, reference), N >= 3 non-collinear.
    with_scale : estimate the scale too (Sim(3)); otherwise SE(3), ``scale = 1``.

    Returns
    -------
    Similarity mapping ``x`` onto ``y``.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 2 or x.shape[1] != 3:
        raise OdofuseError(f"umeyama: need two (N, 3) arrays, got {x.shape} and {y.shape}")
    n = len(x)
    mean_x, mean_y = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mean_x, y - mean_y
    sigma_x = np.sum(xc**2) / n
    cov_xy = yc.T @ xc / n
    u, d, vt = np.linalg.svd(cov_xy)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < 2:
        raise OdofuseError("umeyama: degenerate point set (collinear or too few points)")
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0.0:
        s[2, 2] = -1.0
    R = u @ s @ vt
    c = float(np.trace(np.diag(d) @ s) / sigma_x) if with_scale else 1.0
    t = mean_y - c * R @ mean_x
    return Similarity(R=R, t_m=t, scale=c)
