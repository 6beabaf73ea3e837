"""A tiny synthetic drive for fusion tests: constant speed on a circle, exact sensors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.geometry import inv_T, make_T, relative_T, rot_z, so3_exp
from odofuse.core.imu import InitialState
from odofuse.core.sigma import SensorSigma
from odofuse.core.types import GpsFixes, ImuSamples, Trajectory
from odofuse.fusion.inputs import FusionInputs

G = 9.81
# KITTI-like extrinsics: cam z = imu x, cam x = -imu y, cam y = -imu z, plus a lever arm.
R_CAM0_IMU = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
T_CAM0_IMU = make_T(R_CAM0_IMU, np.array([-0.3, 0.7, -1.1]))


@dataclass(frozen=True)
class Drive:
    truth: Trajectory
    imu: ImuSamples
    v_level_mps: np.ndarray


def circle_drive(n: int = 300, dt_s: float = 0.1, speed_mps: float = 10.0,
                 yaw_rate_radps: float = 0.1) -> Drive:
    """Planar circle at constant speed; IMU readings exact (specific force incl. gravity)."""
    t = np.arange(n) * dt_s
    yaw = yaw_rate_radps * t
    r = speed_mps / yaw_rate_radps
    p = np.stack([r * np.sin(yaw), r * (1.0 - np.cos(yaw)), np.zeros(n)], axis=1)
    v = np.stack([speed_mps * np.cos(yaw), speed_mps * np.sin(yaw), np.zeros(n)], axis=1)
    truth = Trajectory(t, make_T(rot_z(yaw), p), "level", "imu")
    accel = np.tile([0.0, speed_mps * yaw_rate_radps, G], (n, 1))
    gyro = np.tile([0.0, 0.0, yaw_rate_radps], (n, 1))
    return Drive(truth, ImuSamples(t, accel, gyro), v)


def vo_from_truth(truth: Trajectory, rng: np.random.Generator, sigma_m: float = 0.0,
                  sigma_rad: float = 0.0) -> np.ndarray:
    """(N-1, 4, 4) cam0 relative poses from the true IMU track, with optional noise."""
    T_ii = relative_T(truth.T_world_body)
    if sigma_m > 0 or sigma_rad > 0:
        from odofuse.core.geometry import so3_exp

        noise = make_T(so3_exp(rng.standard_normal((len(T_ii), 3)) * sigma_rad),
                       rng.standard_normal((len(T_ii), 3)) * sigma_m)
        T_ii = T_ii @ noise
    return T_CAM0_IMU @ T_ii @ inv_T(T_CAM0_IMU)


def noisy_gps(truth: Trajectory, rng: np.random.Generator, sigma_m: float,
              drop: np.ndarray | None = None) -> GpsFixes:
    p = truth.p_world_m + rng.standard_normal((len(truth), 3)) * sigma_m
    keep = np.ones(len(truth), bool) if drop is None else ~drop
    return GpsFixes(truth.t_s[keep], np.zeros((int(keep.sum()), 3)), p[keep])


def true_init(drive: Drive) -> InitialState:
    return InitialState(drive.truth.p_world_m[0], drive.v_level_mps[0],
                        drive.truth.R_world_body[0], "ground_truth", "test")


def sigmas(vision_m: float = 0.05, vision_rad: float = 0.005, gps_m: float = 1.5,
           imu_m: float = 0.05, imu_rad: float = 0.005) -> dict[str, SensorSigma]:
    return {"vision": SensorSigma(vision_m, vision_rad, "manufacturer", "test"),
            "gps": SensorSigma(gps_m, None, "manufacturer", "test"),
            "imu": SensorSigma(imu_m, imu_rad, "manufacturer", "test")}


def inputs(drive: Drive, rng: np.random.Generator, *, vo: bool = True, gps_sigma_m: float = 1.5,
           vo_sigma_m: float = 0.02, vo_sigma_rad: float = 0.002, imu_track: bool = True,
           gps: GpsFixes | None = None) -> FusionInputs:
    """FusionInputs with IMU, (noisy) VO and noisy GPS; the IMU track is the truth drifted."""
    track = None
    if imu_track:
        # an IMU dead-reckoning track with a slow drift (velocity error 0.2 m/s east)
        T = drive.truth.T_world_body.copy()
        T[:, 0, 3] += 0.2 * drive.truth.t_s
        track = Trajectory(drive.truth.t_s, T, "level", "imu")
    vo_T = vo_from_truth(drive.truth, rng, vo_sigma_m, vo_sigma_rad) if vo else None
    gps = noisy_gps(drive.truth, rng, gps_sigma_m) if gps is None else gps
    return FusionInputs(drive.truth.t_s, true_init(drive),
                        sigmas(vision_m=max(vo_sigma_m, 1e-3), vision_rad=max(vo_sigma_rad, 1e-4),
                               gps_m=gps_sigma_m),
                        imu=drive.imu, imu_track=track, vo_T_prev_curr=vo_T,
                        vo_failed=None if not vo else np.zeros(len(drive.truth) - 1, bool),
                        T_cam0_imu=T_CAM0_IMU if vo else None, gps=gps)


def drifting_vo(truth: Trajectory, drift_rad_per_m: float) -> np.ndarray:
    """cam0 VO steps of the true motion whose rotation turns ``drift_rad_per_m`` too far
    about the IMU's z axis per metre travelled (a steady heading drift)."""
    T_ii = relative_T(truth.T_world_body)
    step_m = np.linalg.norm(T_ii[:, :3, 3], axis=1)
    for k, d in enumerate(step_m):
        T_ii[k, :3, :3] = T_ii[k, :3, :3] @ so3_exp(np.array([0.0, 0.0, drift_rad_per_m * d]))
    return T_CAM0_IMU @ T_ii @ inv_T(T_CAM0_IMU)
