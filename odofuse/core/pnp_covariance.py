"""Covariance of a PnP relative pose from its reprojection Jacobian (pure NumPy).

A PnP solution ``T_curr_prev`` maps 3-D points of the previous camera into the current one,
``X_c = R_cp X_p + t_cp``, and projects them with the pinhole ``K``. The VO hands on the
inverse, ``T_prev_curr = [R, t]`` (pose of the current camera in the previous one), whose
error the filters model as ``T_vo = [R exp(phi), t + dt]``: a translation error ``dt`` in
the previous camera's axes and a rotation error ``phi`` right-multiplied (in the current
camera's axes). With that perturbation ``X_c = exp(-phi) R^T (X_p - t - dt)``, so to first
order

    dX_c / d dt  = -R^T,        dX_c / d phi = [X_c]_x,

and the Jacobian of the pixels ``J = d pi / dX_c @ [-R^T, [X_c]_x]`` (2M x 6) gives the
Gauss-Newton covariance ``Sigma = s^2 (J^T J)^-1`` of ``[dt, phi]`` for pixel residuals of
variance ``s^2``, with the rotation-translation cross terms. ``s`` is estimated robustly
from the residuals at the solution (1.4826 times their median absolute value). The 3-D
points are treated as exact: their stereo depth error reaches the residuals only through
the reprojection, so the figure is a lower bound that a global factor may inflate.
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import skew

__all__ = ["pnp_jacobian", "pnp_covariance", "robust_sigma_px"]

_MAD_TO_STD = 1.482602218505602
"""Ratio of a normal variable's std to its median absolute value."""


def _points_curr(T_prev_curr: np.ndarray, p_prev_m: np.ndarray) -> np.ndarray:
    R, t = T_prev_curr[:3, :3], T_prev_curr[:3, 3]
    return (p_prev_m - t) @ R  # R^T (X_p - t), row-wise


def pnp_jacobian(T_prev_curr: np.ndarray, p_prev_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(2M, 6) Jacobian of the current pixels w.r.t. ``[dt (m), phi (rad)]``.

    Parameters
    ----------
    T_prev_curr : (4, 4) pose of the current camera in the previous one.
    p_prev_m : (M, 3) points in the previous camera (m), in front of the current one.
    K : (3, 3) pinhole intrinsics (no skew).

    Returns
    -------
    Rows ``2i, 2i+1`` are ``(du_i, dv_i)`` of point ``i``; columns ``[dt_xyz, phi_xyz]``
    with ``T_vo = [R exp(phi), t + dt]`` (module docstring).
    """
    T = np.asarray(T_prev_curr, float)
    X = _points_curr(T, np.asarray(p_prev_m, float).reshape(-1, 3))
    fx, fy = float(K[0, 0]), float(K[1, 1])
    x, y, z = X[:, 0], X[:, 1], X[:, 2]
    dpi = np.zeros((len(X), 2, 3))
    dpi[:, 0, 0], dpi[:, 0, 2] = fx / z, -fx * x / z**2
    dpi[:, 1, 1], dpi[:, 1, 2] = fy / z, -fy * y / z**2
    dX = np.concatenate([np.broadcast_to(-T[:3, :3].T, (len(X), 3, 3)), skew(X)], axis=2)
    return (dpi @ dX).reshape(-1, 6)


def robust_sigma_px(residual_px: np.ndarray, dof: int = 6) -> float:
    """Robust std of pixel residual components: 1.4826 x their median absolute value,
    times ``sqrt(n / (n - dof))`` for the ``dof`` parameters fitted to them."""
    r = np.abs(np.asarray(residual_px, float).reshape(-1))
    n = len(r)
    if n <= dof:
        return float("nan")
    return float(_MAD_TO_STD * np.median(r) * np.sqrt(n / (n - dof)))


def pnp_covariance(T_prev_curr: np.ndarray, p_prev_m: np.ndarray, uv_curr_px: np.ndarray,
                   K: np.ndarray, min_sigma_px: float = 0.05,
                   max_cond: float = 1e12) -> np.ndarray:
    """(6, 6) covariance of ``[dt (m), phi (rad)]`` of a PnP pose (module docstring).

    Parameters
    ----------
    T_prev_curr : (4, 4) the solution: pose of the current camera in the previous one.
    p_prev_m : (M, 3) the inliers' points in the previous camera (m).
    uv_curr_px : (M, 2) their pixels in the current image.
    K : (3, 3) intrinsics.
    min_sigma_px : floor on the residual std (px), so that exact (noise-free) pixels do
        not claim a zero covariance.
    max_cond : largest condition number of ``J^T J`` accepted.

    Returns
    -------
    ``s^2 (J^T J)^-1`` with ``s`` the robust residual std (:func:`robust_sigma_px`), at
    least ``min_sigma_px``; all NaN with fewer than 4 points, a point behind the camera
    or a degenerate ``J^T J``.
    """
    nan = np.full((6, 6), np.nan)
    T = np.asarray(T_prev_curr, float)
    P = np.asarray(p_prev_m, float).reshape(-1, 3)
    uv = np.asarray(uv_curr_px, float).reshape(-1, 2)
    if len(P) < 4 or len(uv) != len(P):
        return nan
    X = _points_curr(T, P)
    if not np.all(X[:, 2] > 0) or not np.all(np.isfinite(X)):
        return nan
    proj = X @ np.asarray(K, float).T
    r = proj[:, :2] / proj[:, 2:3] - uv
    s = max(robust_sigma_px(r), float(min_sigma_px))
    J = pnp_jacobian(T, P, K)
    JtJ = J.T @ J
    if not np.isfinite(s) or np.linalg.cond(JtJ) > max_cond:
        return nan
    C = s**2 * np.linalg.inv(JtJ)
    return 0.5 * (C + C.T)
