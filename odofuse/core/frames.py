"""Changes of frame between the navigation ("level") frame and the cam0-first frame.

Estimators work in the level frame (ENU axes, origin at the dataset's first fix, body = IMU);
vision works in cam0. Results are reported in KITTI's convention, the pose of cam0 in the
first cam0 frame, when the dataset has cameras.
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geodesy import oxts_to_T_level_imu
from odofuse.core.geometry import inv_T
from odofuse.core.types import GpsFixes, Trajectory

__all__ = ["level_truth", "level_to_cam0_first", "T_cam0first_level", "cam0_to_level"]


def level_truth(gps_truth: GpsFixes, rpy_rad: np.ndarray) -> Trajectory:
    """True IMU track ``T_level_imu`` from RTK-grade fixes and OXTS attitude.

    Positions are the fixes' ``p_enu_m`` (the level frame of the dataset), attitudes the OXTS
    roll/pitch/yaw. (N,) fixes and (N, 3) angles -> Trajectory("level", "imu").
    """
    T = oxts_to_T_level_imu(gps_truth.lla_deg_deg_m, rpy_rad)
    T[:, :3, 3] = gps_truth.p_enu_m
    return Trajectory(gps_truth.t_s, T, world="level", body="imu")


def T_cam0first_level(T_level_imu0: np.ndarray, T_cam0_imu: np.ndarray) -> np.ndarray:
    """(4, 4) pose of the level frame in the cam0 frame of the first pose ``T_level_imu0``."""
    T_level_cam0 = T_level_imu0 @ inv_T(T_cam0_imu)
    return inv_T(T_level_cam0)


def level_to_cam0_first(traj: Trajectory, T_cam0_imu: np.ndarray,
                        T_cam0first_level_: np.ndarray) -> Trajectory:
    """Express an IMU track of the level frame as cam0 poses in the cam0-first frame.

    ``T_cam0first_cam0_k = T_cam0first_level @ T_level_imu_k @ inv(T_cam0_imu)``.
    """
    if traj.world != "level" or traj.body != "imu":
        raise ValueError(f"expected a level/imu track, got {traj.world}/{traj.body}")
    T = T_cam0first_level_ @ traj.T_world_body @ inv_T(T_cam0_imu)
    return Trajectory(traj.t_s, T, world="cam0_first", body="cam0")


def cam0_to_level(traj: Trajectory, T_cam0_imu: np.ndarray,
                  T_cam0first_level_: np.ndarray) -> Trajectory:
    """Inverse of :func:`level_to_cam0_first`: cam0-first/cam0 -> level/imu."""
    if traj.body != "cam0":
        raise ValueError(f"expected a cam0 track, got {traj.world}/{traj.body}")
    T = inv_T(T_cam0first_level_) @ traj.T_world_body @ T_cam0_imu
    return Trajectory(traj.t_s, T, world="level", body="imu")
