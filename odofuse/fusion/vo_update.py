"""The VO relative-pose measurement of the joint filter, with VO's boresight, scale and drift.

A VO step says how the IMU moved between the clone (the previous frame's pose) and the
current pose: a translation in the previous IMU frame and a rotation. VO's translation
comes out of the camera; turned into the IMU frame with ``T_cam0_imu``, its direction is
off by what the written camera-IMU rotation and VO's own systematic error (a depth bias on
a one-sided scene) make it: on KITTI drives 2011_09_26_drive_0039 and _0001 VO's
per-frame direction of travel is 0.3-0.5 deg off the truth's, steady over the drive, and of
a sign that differs between the two (``docs/joint_filter.md``). A gyro that holds the
heading then meets a translation that keeps pointing aside, and the track drifts sideways.
The boresight states ``vo_bore = (pitch, yaw)`` (rad) turn VO's measured translation:

    t_vo = exp([0, pitch, yaw]) R_clone^T (p - p_clone)

so the filter learns that offset where the non-holonomic constraint (the car moves along
its forward axis) and the gyro say where the car goes. VO's distance scale (a baseline or
depth bias: ``vo_scale`` = s, VO reads ``(1 + s)`` times the motion) scales it:

    t_vo = (1 + s) exp([0, pitch, yaw]) R_clone^T (p - p_clone)

learnt against GPS, or against the accelerometer where the speed changes. VO's rotation
drift ``vo_drift`` = d (rad per metre travelled, in the current IMU frame: a far point's
bearing bias, a turn VO under-measures) turns VO's measured rotation:

    R_vo = R_clone^T R exp(d |t|),   |t| = |R_clone^T (p - p_clone)|

Against the gyro it is the difference of the two rotations, the same as a gyro bias; the
gyro's bias prior (its grade) says which of the two drifts. Pure numpy.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from odofuse.core.geometry import so3_exp, so3_log
from odofuse.fusion.eskf_layout import (
    ATT,
    CLONE_ATT,
    CLONE_POS,
    POS,
    VO_BORE,
    VO_DRIFT,
    VO_SCALE,
    skew,
)

__all__ = ["vo_model"]


class _VoState(Protocol):
    """What :func:`vo_model` reads of the filter state (``odofuse.fusion.eskf.EskfState``)."""

    n: int
    p: np.ndarray
    R: np.ndarray
    clone_p: np.ndarray
    clone_R: np.ndarray
    vo_bore: np.ndarray
    vo_scale: np.ndarray
    vo_drift: np.ndarray


def vo_model(kf: _VoState, T_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residual and Jacobian of a VO step ``T_rel`` (``T_imuprev_imucurr``) at ``kf``.

    Returns
    -------
    ``(r (6,), H (6, n))``: ``r = [t_vo - h_t, log(R_pred^T R_vo)]``, translation in the
    previous IMU frame (m), rotation error in the current IMU frame (rad); ``H`` its
    Jacobian in ``kf``'s error state.
    """
    Rc_t = kf.clone_R.T
    dp = kf.p - kf.clone_p
    u = Rc_t @ dp  # the predicted translation in the previous IMU frame
    beta = np.array([0.0, kf.vo_bore[0], kf.vo_bore[1]])
    R_b = so3_exp(beta)
    k = 1.0 + float(kf.vo_scale[0])
    r_t = T_rel[:3, 3] - k * R_b @ u
    H = np.zeros((6, kf.n))
    H[:3, POS] = k * R_b @ Rc_t
    H[:3, CLONE_POS] = -k * R_b @ Rc_t
    H[:3, CLONE_ATT] = k * R_b @ Rc_t @ skew(dp)
    # d(exp([b + db]) u)/db = -R_b [u]_x J_r(b), the right Jacobian of SO(3) to first order
    # in b (J_r = I - [b]_x / 2); the pitch and yaw columns
    J_r = np.eye(3) - 0.5 * skew(beta)
    H[:3, VO_BORE] = -k * (R_b @ skew(u) @ J_r)[:, 1:3]
    H[:3, VO_SCALE] = (R_b @ u)[:, None]
    dist_m = float(np.linalg.norm(u))
    d = kf.vo_drift
    R_pred, R1t = Rc_t @ kf.R, kf.R.T
    H[3:, VO_DRIFT] = dist_m * np.eye(3)
    drifting = dist_m > 0.0 and bool(d.any())
    if drifting:  # a drift of zero (the state off, or not yet learnt) turns nothing
        R_d = so3_exp(d * dist_m)
        R_pred, R1t = R_pred @ R_d, R_d.T @ R1t
        # d(exp(d |t|))/dd = |t| J_r(d |t|), the right Jacobian to first order
        H[3:, VO_DRIFT] -= 0.5 * dist_m * skew(d * dist_m)
    r_R = so3_log(R_pred.T @ T_rel[:3, :3])
    H[3:, ATT] = R1t
    H[3:, CLONE_ATT] = -R1t
    if drifting:
        # the drift's rotation grows with the predicted distance: d (u / |u|)^T du/dx
        du = np.outer(d, u / dist_m) @ Rc_t
        H[3:, POS] += du
        H[3:, CLONE_POS] -= du
        H[3:, CLONE_ATT] += du @ skew(dp)
    return np.r_[r_t, r_R], H
