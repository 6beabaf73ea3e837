"""Two-frame stereo bundle adjustment of a relative pose (pure numpy/scipy, no OpenCV).

Refines ``T_curr_prev`` together with the 3-D points seen by both stereo pairs, minimising
the reprojection error in all four images (left/right at ``prev`` and ``curr``) with a robust
(Huber) loss. A rectified stereo observation is ``(u_left, v, u_right = u_left - disparity)``;
a missing disparity simply drops the right-image residual. The points are nuisance
parameters: the Jacobian is sparse (each point touches only its own residuals), which
``scipy.optimize.least_squares`` exploits through ``jac_sparsity``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from odofuse.core.geometry import make_T, so3_exp, so3_log

if TYPE_CHECKING:
    from scipy.sparse import coo_matrix

__all__ = ["StereoObs", "refine_stereo_ba", "triangulate_rectified"]


@dataclass(frozen=True)
class StereoObs:
    """Rectified stereo observations of M points in one frame.

    Attributes
    ----------
    uv_px : (M, 2) left-image positions (px).
    disp_px : (M,) disparities (px), NaN where the right image has no observation.
    """

    uv_px: np.ndarray
    disp_px: np.ndarray


def triangulate_rectified(uv_px: np.ndarray, disp_px: np.ndarray, K: np.ndarray,
                          baseline_m: float) -> np.ndarray:
    """3-D points (M, 3) m in the left camera from rectified stereo (M, 2) px, (M,) px.

    Invalid (NaN or <= 0) disparities give NaN points.
    """
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    d = np.asarray(disp_px, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(d > 0, fx * baseline_m / d, np.nan)
    x = (uv_px[:, 0] - cx) * z / fx
    y = (uv_px[:, 1] - cy) * z / fy
    return np.stack([x, y, z], axis=1)


def _project(p_cam: np.ndarray, K: np.ndarray, baseline_m: float) -> np.ndarray:
    """(M, 3) points in the left camera -> (M, 3) ``(u_left, v, u_right)`` px."""
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    z = p_cam[:, 2]
    u = fx * p_cam[:, 0] / z + cx
    v = fy * p_cam[:, 1] / z + cy
    return np.stack([u, v, u - fx * baseline_m / z], axis=1)


def _observed(obs: StereoObs) -> tuple[np.ndarray, np.ndarray]:
    y = np.column_stack([obs.uv_px, obs.uv_px[:, 0] - obs.disp_px])
    mask = np.ones_like(y, dtype=bool)
    mask[:, 2] = np.isfinite(obs.disp_px)
    return y, mask


def refine_stereo_ba(T_curr_prev: np.ndarray, p_prev_m: np.ndarray, obs_prev: StereoObs,
                     obs_curr: StereoObs, K: np.ndarray, baseline_m: float,
                     huber_px: float = 1.0, max_nfev: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Two-frame stereo bundle adjustment.

    Parameters
    ----------
    T_curr_prev : (4, 4) initial pose of the ``prev`` camera in the ``curr`` camera.
    p_prev_m : (M, 3) initial points in the ``prev`` left camera (m), all finite, z > 0.
    obs_prev, obs_curr : the points' observations in each frame.
    K : (3, 3) rectified intrinsics. baseline_m : stereo baseline (m).
    huber_px : Huber loss scale (px). max_nfev : evaluation budget.

    Returns
    -------
    ``(T_curr_prev, residual_px)``: the refined pose (4, 4) and the per-point RMS of the
    final residuals over that point's observations (M,) in pixels.
    """
    m = len(p_prev_m)
    y_prev, mask_prev = _observed(obs_prev)
    y_curr, mask_curr = _observed(obs_curr)
    R0, t0 = T_curr_prev[:3, :3], T_curr_prev[:3, 3]

    def residuals(x: np.ndarray) -> np.ndarray:
        R = so3_exp(x[:3]) @ R0
        t = x[3:6] + t0
        p = x[6:].reshape(m, 3)
        r_prev = _project(p, K, baseline_m) - y_prev
        r_curr = _project(p @ R.T + t, K, baseline_m) - y_curr
        return np.concatenate([r_prev[mask_prev], r_curr[mask_curr]])

    from scipy.optimize import least_squares

    x0 = np.concatenate([np.zeros(6), np.asarray(p_prev_m, dtype=float).ravel()])
    sol = least_squares(residuals, x0, jac_sparsity=_sparsity(m, mask_prev, mask_curr),
                        loss="huber", f_scale=huber_px, max_nfev=max_nfev, x_scale="jac",
                        method="trf", tr_solver="lsmr")
    x = sol.x
    R = so3_exp(x[:3]) @ R0
    T = make_T(R, x[3:6] + t0)
    res = _per_point_rms(residuals(x), m, mask_prev, mask_curr)
    # orthonormalise against drift of the incremental update
    T[:3, :3] = so3_exp(so3_log(T[:3, :3]))
    return T, res


def _sparsity(m: int, mask_prev: np.ndarray, mask_curr: np.ndarray) -> coo_matrix:
    """Jacobian structure: prev residuals depend on their point, curr ones also on the pose."""
    from scipy.sparse import coo_matrix

    pt_prev = np.nonzero(mask_prev)[0]
    pt_curr = np.nonzero(mask_curr)[0]
    pts = np.concatenate([pt_prev, pt_curr])
    n_res = len(pts)
    rows = [np.repeat(np.arange(n_res), 3)]
    cols = [(6 + 3 * pts[:, None] + np.arange(3)[None, :]).ravel()]
    r_curr = np.arange(len(pt_prev), n_res)
    rows.append(np.repeat(r_curr, 6))
    cols.append(np.tile(np.arange(6), len(r_curr)))
    r, c = np.concatenate(rows), np.concatenate(cols)
    return coo_matrix((np.ones(len(r), dtype=int), (r, c)), shape=(n_res, 6 + 3 * m))


def _per_point_rms(r: np.ndarray, m: int, mask_prev: np.ndarray,
                   mask_curr: np.ndarray) -> np.ndarray:
    point = np.concatenate([np.nonzero(mask_prev)[0], np.nonzero(mask_curr)[0]])
    ss = np.bincount(point, weights=r**2, minlength=m)
    n = np.bincount(point, minlength=m)
    return np.sqrt(ss / np.maximum(n, 1))
