"""The synthetic drive's sensors: IMU, OXTS record, wheel speed and the camera-IMU pose.

- IMU: ``accel = R_level_imu^T (a_level - g)``, ``g = (0, 0, -9.81)`` (at rest it reads
  +9.81 on z), ``gyro`` = body angular rate. Errors: with ``imu.grade="custom"`` a constant
  bias drawn once per axis (``N(0, imu.*_bias_*)``) and white noise per sample
  (``N(0, imu.*_noise_std_*)``; the defaults are a consumer MEMS IMU); with a grade of
  :data:`odofuse.core.noise.IMU_GRADES` its datasheet white noise, a turn-on bias and a
  Gauss-Markov bias random walk (correlation time ``imu.bias_tau_s``). The OXTS record
  stores these readings; position, attitude and velocity in it are the truth.
- IMU mounting (``imu.mount_rpy_deg``, default zero): the IMU is turned in the car by
  ``R_car_imu = Rz(yaw) Ry(pitch) Rx(roll)``; its readings (true specific force and rate,
  then the errors) are in its own axes, ``R_car_imu^T`` times the car's. Everything else
  stays in the car frame (the frame "imu" of the tracks, :mod:`odofuse.core.mounting`):
  the OXTS poses, velocities and forward/left/up columns, the ground truth and
  ``T_cam0_imu``.
- Position to lat/lon/alt: inverse of the devkit's Mercator about ``geo.origin_*``, so the
  reader's ground truth equals the generated trajectory to rounding.
- Wheel speed: the forward speed of the car (its x axis, ``(R_level_imu^T v_level)_x``
  of the motion, which is in the car frame) at the OXTS times, times
  ``1 + speed.scale_error``, plus white noise ``N(0, speed.noise_std_mps^2)``; exactly 0 at
  standstill (as a wheel encoder reads).
- Calibration: :func:`synthetic_T_cam0_imu` is the true camera-IMU pose;
  :func:`written_T_cam0_imu` the one the drive's files state (``calib_error.cam_imu_deg``).
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geodesy import level_m_to_lla
from odofuse.core.geometry import (
    inv_T,
    make_T,
    relative_T,
    rot_from_rpy,
    so3_exp,
    so3_log,
    wrap_angle,
)
from odofuse.core.noise import IMU_GRADES, imu_errors
from odofuse.sim.params import SyntheticParams
from odofuse.sim.route import GRAVITY_MPS2, TrueMotion

__all__ = ["synthetic_T_cam0_imu", "written_T_cam0_imu", "imu_readings", "oxts_records",
           "wheel_speed"]


def synthetic_T_cam0_imu() -> np.ndarray:
    """A KITTI-like pose of the IMU in the rectified cam0: the IMU is 1.08 m behind, 0.73 m
    below and 0.32 m left of cam0 (cf. 2011_09_30: -0.316, 0.734, -1.138), with a
    misalignment of a few tenths of a degree. Axes: cam x = -imu y, y = -imu z, z = imu x."""
    R_base = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    R = so3_exp(np.array([0.004, -0.006, 0.003])) @ R_base
    return make_T(R, np.array([-0.32, 0.73, -1.08]))


def written_T_cam0_imu(params: SyntheticParams, T_cam0_imu: np.ndarray) -> np.ndarray:
    """(4, 4) the ``T_cam0_imu`` the drive's files state: the true one with the camera
    yawed by ``calib_error.cam_imu_deg`` about the IMU's z axis, about its own centre."""
    if not params.calib_error.cam_imu_deg:
        return T_cam0_imu
    T_imu_cam = inv_T(T_cam0_imu)
    a = np.radians(params.calib_error.cam_imu_deg)
    R_z = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return inv_T(make_T(R_z @ T_imu_cam[:3, :3], T_imu_cam[:3, 3]))


def _R_car_imu(params: SyntheticParams) -> np.ndarray:
    """(3, 3) the IMU's mounting in the car (``imu.mount_rpy_deg``)."""
    return rot_from_rpy(*np.radians(np.asarray(params.imu.mount_rpy_deg, dtype=float)))[0]


def imu_readings(motion: TrueMotion, params: SyntheticParams,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Measured ``(accel_mps2, gyro_radps)``, (N, 3) each, in the IMU's own axes (the car
    frame's turned by ``imu.mount_rpy_deg``)."""
    R = motion.T_level_imu[:, :3, :3]
    g = np.array([0.0, 0.0, -GRAVITY_MPS2])
    f_true = np.einsum("nji,nj->ni", R, motion.a_level_mps2 - g)
    omega = motion.omega_imu_radps
    if params.imu.rates == "interval_mean":
        omega = interval_mean_rates(motion.T_level_imu, motion.t_s, omega[0])
    if any(params.imu.mount_rpy_deg):
        R_car_imu = _R_car_imu(params)
        f_true, omega = f_true @ R_car_imu, omega @ R_car_imu  # R^T x, row-wise
    n = len(f_true)
    if params.imu.grade in IMU_GRADES:
        da, dg = imu_errors(motion.t_s, IMU_GRADES[params.imu.grade], params.imu.bias_tau_s, rng)
        return f_true + da, omega + dg
    accel = (f_true + rng.normal(0, params.imu.accel_bias_mps2, 3)
             + rng.normal(0, params.imu.accel_noise_std_mps2, (n, 3)))
    gyro = (omega + rng.normal(0, params.imu.gyro_bias_radps, 3)
            + rng.normal(0, params.imu.gyro_noise_std_radps, (n, 3)))
    return accel, gyro


def interval_mean_rates(T_level_imu: np.ndarray, t_s: np.ndarray, omega0_radps: np.ndarray
                        ) -> np.ndarray:
    """(N, 3) mean angular rates over each interval since the previous sample, in the IMU
    frame (rad/s): ``log(R_{k-1}^T R_k) / (t_k - t_{k-1})``, the first sample's given
    (``omega0_radps``). Integrated as ``R_{k-1} exp(w_k dt)`` they give the attitudes back.

    Parameters
    ----------
    T_level_imu : (N, 4, 4) poses. t_s : (N,) times (s), increasing.
    """
    dR = relative_T(T_level_imu)[:, :3, :3]
    dt = np.diff(np.asarray(t_s, float))
    return np.vstack([np.asarray(omega0_radps, float)[None],
                      so3_log(dR) / dt[:, None]])


def oxts_records(motion: TrueMotion, accel_mps2: np.ndarray, gyro_radps: np.ndarray,
                 params: SyntheticParams) -> np.ndarray:
    """(N, 30) OXTS records: true lla/attitude/velocity, measured accelerations and rates."""
    origin = np.array([params.geo.origin_lat_deg, params.geo.origin_lon_deg,
                       params.geo.origin_alt_m])
    lla = level_m_to_lla(motion.T_level_imu[:, :3, 3], origin)
    rpy = motion.rpy_rad.copy()
    rpy[:, 2] = wrap_angle(rpy[:, 2])
    v = motion.v_level_mps
    yaw = rpy[:, 2]
    vf = v[:, 0] * np.cos(yaw) + v[:, 1] * np.sin(yaw)
    vl = -v[:, 0] * np.sin(yaw) + v[:, 1] * np.cos(yaw)
    R_tilt = rot_from_rpy(rpy[:, 0], rpy[:, 1], np.zeros(len(rpy)))  # body -> yaw-only frame
    a_car, w_car = accel_mps2, gyro_radps
    if any(params.imu.mount_rpy_deg):  # forward/left/up are the car's axes
        R_car_imu = _R_car_imu(params)
        a_car, w_car = accel_mps2 @ R_car_imu.T, gyro_radps @ R_car_imu.T
    a_flu = np.einsum("nij,nj->ni", R_tilt, a_car)
    w_flu = np.einsum("nij,nj->ni", R_tilt, w_car)
    n = len(lla)
    status = np.tile([0.02, 0.01, 4.0, 10.0, 4.0, 4.0, 4.0], (n, 1))
    return np.column_stack([lla, rpy, v[:, 1], v[:, 0], vf, vl, v[:, 2], accel_mps2, a_flu,
                            gyro_radps, w_flu, status])


def wheel_speed(motion: TrueMotion, params: SyntheticParams,
                rng: np.random.Generator) -> np.ndarray:
    """(N,) measured forward speed (m/s) at the frame (OXTS) times: the true speed along
    the car's x axis times ``1 + speed.scale_error`` plus ``N(0, speed.noise_std_mps^2)``;
    0 where the car stands still."""
    R = motion.T_level_imu[:, :3, :3]
    v_fwd = np.einsum("nj,nj->n", R[:, :, 0], motion.v_level_mps)
    noise = rng.normal(0.0, params.speed.noise_std_mps, len(v_fwd))
    return np.where(np.abs(v_fwd) < 1e-6, 0.0,
                    v_fwd * (1.0 + params.speed.scale_error) + noise)
