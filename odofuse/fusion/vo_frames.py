"""Visual odometry in the IMU frame: a cam0 step turned into the IMU's motion
(:func:`vo_in_imu`), and its covariance (:func:`vo_noise_imu` from the vision sigma,
:func:`vo_cov_in_imu` from a step's own cam0 covariance). Pure numpy."""

from __future__ import annotations

from typing import Any

import numpy as np

from odofuse.core.geometry import inv_T

__all__ = ["vo_in_imu", "vo_noise_imu", "vo_cov_in_imu"]


def vo_in_imu(T_prev_curr_cam0: np.ndarray, T_cam0_imu: np.ndarray) -> np.ndarray:
    """VO motion of the IMU, ``inv(T_cam0_imu) @ T_prev_curr @ T_cam0_imu``.

    Parameters
    ----------
    T_prev_curr_cam0 : (..., 4, 4) pose of cam0 at a frame in cam0 at the previous one.
    T_cam0_imu : (4, 4) IMU to cam0.
    """
    return inv_T(T_cam0_imu) @ T_prev_curr_cam0 @ T_cam0_imu


def vo_noise_imu(sigma: Any, T_cam0_imu: np.ndarray, moment: bool = False) -> np.ndarray:
    """(6, 6) covariance of one VO step in the IMU frame
    (:meth:`odofuse.fusion.inputs.FusionInputs.vo_noise_imu`).

    Parameters
    ----------
    sigma : the vision ``SensorSigma`` (``position_m``, optional per-cam0-axis
        ``position_axes_m``, ``orientation_rad``, optional ``moment``). T_cam0_imu : (4, 4)
        IMU to cam0.
    moment : use the sigma's (6, 6) second moment where it has one (cross terms included,
        :func:`vo_cov_in_imu` of a step without rotation); else the per-axis stds.
    """
    M = getattr(sigma, "moment", None) if moment else None
    if M is not None:
        return vo_cov_in_imu(np.asarray(M, float), np.eye(4), T_cam0_imu)
    axes = getattr(sigma, "position_axes_m", None)
    s_p = np.full(3, float(sigma.position_m)) if axes is None else np.asarray(axes, float)
    R_cam0_imu = np.asarray(T_cam0_imu, float)[:3, :3]
    out = np.zeros((6, 6))
    out[:3, :3] = R_cam0_imu.T @ np.diag(s_p**2) @ R_cam0_imu
    out[3:, 3:] = np.eye(3) * float(sigma.orientation_rad) ** 2
    return out


def vo_cov_in_imu(cov_cam0: np.ndarray, T_prev_curr_cam0: np.ndarray,
                  T_cam0_imu: np.ndarray) -> np.ndarray:
    """Covariance of VO steps turned from cam0 into the IMU frame, cross terms included.

    A cam0 step error ``T_vo = [R exp(phi), t + dt]`` moves the IMU step
    (:func:`vo_in_imu`) by ``phi_imu = R_ci^T phi`` and ``dt_imu = R_ci^T (dt - R [p]_x
    phi)``, with ``R_ci``, ``p`` the rotation and translation of ``T_cam0_imu`` (the lever
    arm term ``R [p]_x phi`` is the IMU origin swung by the rotation error). So ``C_imu =
    B C B^T`` with ``B = [[R_ci^T, -R_ci^T R [p]_x], [0, R_ci^T]]``.

    Parameters
    ----------
    cov_cam0 : (..., 6, 6) covariances of ``[dt (m, previous cam0), phi (rad)]``.
    T_prev_curr_cam0 : (..., 4, 4) the cam0 steps. T_cam0_imu : (4, 4) IMU to cam0.
    """
    T_ci = np.asarray(T_cam0_imu, float)
    Rt = T_ci[:3, :3].T
    p = T_ci[:3, 3]
    px = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    R = np.asarray(T_prev_curr_cam0, float)[..., :3, :3]
    B = np.zeros(R.shape[:-2] + (6, 6))
    B[..., :3, :3] = Rt
    B[..., 3:, 3:] = Rt
    B[..., :3, 3:] = -Rt @ R @ px
    C = B @ np.asarray(cov_cam0, float) @ np.swapaxes(B, -1, -2)
    return 0.5 * (C + np.swapaxes(C, -1, -2))
