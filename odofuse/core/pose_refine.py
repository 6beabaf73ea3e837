"""A pair's relative pose refined on near 3-D points and far bearings (pure numpy/scipy).

A one-frame stereo depth errs by ``dZ = Z^2 / (f b) dd`` for a disparity error ``dd``, so a
far point's depth says little, while its direction is as good as a near point's. Here near
points enter as 3-D points (reprojection error) and far points as bearings: by their
distance from the epipolar line of their previous pixel (the reprojection error minimised
over the point's depth). Bearings fix the rotation and the direction of travel, and none
of the far points' depths enters: the distance travelled rests on the near points alone.
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import make_T, skew, so3_exp

__all__ = ["epipolar_distance_px", "refine_near_points_far_bearings"]


def epipolar_distance_px(T_curr_prev: np.ndarray, uv_prev_px: np.ndarray,
                         uv_curr_px: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Signed distance (px) of each current pixel from the epipolar line of its previous one.

    Parameters
    ----------
    T_curr_prev : (4, 4) pose of the previous camera in the current one
        (``x_curr = R x_prev + t``).
    uv_prev_px, uv_curr_px : (M, 2) matched pixels of the previous and current images.
    K : (3, 3) intrinsics of both (rectified) images.

    Returns
    -------
    (M,) distances; 0 for a pair consistent with some depth along the previous ray.
    """
    return _line_distance(T_curr_prev, np.linalg.inv(K), _homogeneous(uv_prev_px),
                          _homogeneous(uv_curr_px))


def _homogeneous(uv_px: np.ndarray) -> np.ndarray:
    return np.column_stack([uv_px, np.ones(len(uv_px))])


def _line_distance(T_curr_prev: np.ndarray, K_inv: np.ndarray, p1: np.ndarray,
                   p2: np.ndarray) -> np.ndarray:
    """:func:`epipolar_distance_px` of homogeneous pixels ``p1``, ``p2`` (M, 3), given
    ``K^-1``."""
    E = skew(T_curr_prev[:3, 3]) @ T_curr_prev[:3, :3]
    F = K_inv.T @ E @ K_inv
    lines = p1 @ F.T  # (M, 3): l = F p1
    norm = np.hypot(lines[:, 0], lines[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(norm > 0, np.sum(p2 * lines, axis=1) / norm, 0.0)


def _project_px(T_curr_prev: np.ndarray, p_prev_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    p = p_prev_m @ T_curr_prev[:3, :3].T + T_curr_prev[:3, 3]
    uvw = p @ K.T
    return uvw[:, :2] / uvw[:, 2:3]


def refine_near_points_far_bearings(T_curr_prev: np.ndarray, p_near_prev_m: np.ndarray,
                                    uv_near_curr_px: np.ndarray, uv_far_prev_px: np.ndarray,
                                    uv_far_curr_px: np.ndarray, K: np.ndarray,
                                    max_nfev: int = 50) -> np.ndarray:
    """Least-squares pose from near points' reprojection errors and far points' epipolar
    distances (see the module docstring), both in pixels, equally weighted.

    Parameters
    ----------
    T_curr_prev : (4, 4) initial pose of the previous camera in the current one.
    p_near_prev_m : (N, 3) near points in the previous camera (m); N >= 3 fixes the scale.
    uv_near_curr_px : (N, 2) their pixels in the current image.
    uv_far_prev_px, uv_far_curr_px : (M, 2) far points' pixels in both images.
    K : (3, 3) intrinsics. max_nfev : evaluation budget of the solver.

    Returns
    -------
    (4, 4) refined ``T_curr_prev``; the initial pose when there is nothing to refine on.
    """
    from scipy.optimize import least_squares

    if len(p_near_prev_m) < 3:
        return T_curr_prev
    R0, t0 = T_curr_prev[:3, :3], T_curr_prev[:3, 3]
    # what every evaluation shares, computed once
    K_inv, p1, p2 = np.linalg.inv(K), _homogeneous(uv_far_prev_px), _homogeneous(uv_far_curr_px)

    def pose(x: np.ndarray) -> np.ndarray:
        return make_T(so3_exp(x[:3]) @ R0, t0 + x[3:])

    def residuals(x: np.ndarray) -> np.ndarray:
        T = pose(x)
        r_near = (_project_px(T, p_near_prev_m, K) - uv_near_curr_px).ravel()
        r_far = _line_distance(T, K_inv, p1, p2)
        return np.concatenate([r_near, r_far])

    sol = least_squares(residuals, np.zeros(6), method="lm", max_nfev=max_nfev,
                        x_scale=np.array([1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2]))
    T = pose(sol.x)
    return T if np.all(np.isfinite(T)) else T_curr_prev
