"""Changes of frame between the navigation ("level") frame and the cam0-first frame.

Estimators work in the level frame (ENU axes, origin at the dataset's first fix, body = IMU);
vision works in cam0. Results are reported in KITTI's convention, the pose of cam0 in the
first cam0 frame, when the dataset has cameras. A :class:`GeoReference` maps a run's output
frame back to WGS84 (latitude, longitude, altitude) for drives with GPS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.geodesy import level_m_to_lla, oxts_to_T_level_imu
from odofuse.core.geometry import inv_T
from odofuse.core.types import GpsFixes, Trajectory
from odofuse.errors import FusionError

__all__ = ["level_truth", "level_to_cam0_first", "T_cam0first_level", "cam0_to_level",
           "register_truths", "to_output_frame", "GeoReference", "geo_reference",
           "world_to_lla"]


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
        raise FusionError(f"expected a level/imu track, got {traj.world}/{traj.body}")
    T = T_cam0first_level_ @ traj.T_world_body @ inv_T(T_cam0_imu)
    return Trajectory(traj.t_s, T, world="cam0_first", body="cam0")


def cam0_to_level(traj: Trajectory, T_cam0_imu: np.ndarray,
                  T_cam0first_level_: np.ndarray) -> Trajectory:
    """Inverse of :func:`level_to_cam0_first`: cam0-first/cam0 -> level/imu."""
    if traj.body != "cam0":
        raise FusionError(f"expected a cam0 track, got {traj.world}/{traj.body}")
    T = inv_T(T_cam0first_level_) @ traj.T_world_body @ T_cam0_imu
    return Trajectory(traj.t_s, T, world="level", body="imu")


def register_truths(truth_level: Trajectory | None, gt_cam0: Trajectory | None,
                    T_cam0_imu: np.ndarray | None, has_cameras: bool,
                    real: np.ndarray | None = None) -> tuple[str, np.ndarray | None]:
    """The run's output frame, and ``T_cam0first_level`` that maps level tracks into it.

    Returns ``("level", None)`` without cameras; with cameras ``("cam0_first", T)`` where
    ``T`` (4, 4) registers the dataset's two ground truths with each other: the OXTS track
    ``truth_level`` (level/imu) is mapped into the camera ground-truth frame through its
    first pose, then an SE(3) Umeyama fit of those positions onto ``gt_cam0``
    (cam0_first/cam0) absorbs the disagreement of the two. ``real`` (N,) bool leaves records
    out of the fit (KITTI records the logger filled in sit up to 1.2 m along-track from
    poses/06.txt). ``T`` is None without OXTS truth or extrinsics. One fixed change of frame,
    from ground truth only; it feeds no estimator.
    """
    from odofuse.core._align import umeyama
    from odofuse.core.timing import associate

    if not has_cameras:
        return "level", None
    if truth_level is None or T_cam0_imu is None:
        return "cam0_first", None
    T0 = T_cam0first_level(truth_level.T_world_body[0], T_cam0_imu)
    if gt_cam0 is None or len(gt_cam0) < 3:
        return "cam0_first", T0
    truth_c0 = level_to_cam0_first(truth_level, T_cam0_imu, T0)
    if real is not None and real.sum() >= 3:
        truth_c0 = truth_c0.slice(real)
    i, j = associate(truth_c0.t_s, gt_cam0.t_s, max_diff_s=0.02)
    if len(i) < 3:
        return "cam0_first", T0
    sim = umeyama(truth_c0.p_world_m[i], gt_cam0.p_world_m[j], with_scale=False)
    return "cam0_first", sim.apply(T0[None])[0]


def to_output_frame(traj: Trajectory, frame: str, T_cam0_imu: np.ndarray | None,
                    T_c0f_level: np.ndarray | None, absolute: bool) -> Trajectory:
    """A track in the run's output frame (see :func:`register_truths`).

    In the cam0-first frame, models with GPS (``absolute``) go through the fixed change of
    frame ``T_c0f_level``; models without GPS are relative, like VO and KITTI's convention:
    they are anchored on their own first pose. Tracks already in cam0_first pass through.
    """
    if frame == "level" or traj.world == "cam0_first":
        return traj
    if T_cam0_imu is None:
        raise FusionError("to_output_frame: a level track needs T_cam0_imu to go to cam0_first")
    if not absolute or T_c0f_level is None:
        T_c0f_level = T_cam0first_level(traj.T_world_body[0], T_cam0_imu)
    return level_to_cam0_first(traj, T_cam0_imu, T_c0f_level)


@dataclass(frozen=True)
class GeoReference:
    """Where a run's output frame sits on the Earth.

    Attributes
    ----------
    origin_lla_deg_deg_m : (3,) latitude, longitude (deg), altitude (m) of the level frame's
        origin (the dataset's first fix: the level frame is the devkit's Mercator about it).
    T_level_world : (4, 4) pose of the output frame in the level frame (the identity when
        the output frame is the level frame; ``inv(T_cam0first_level)`` in cam0_first).
    """

    origin_lla_deg_deg_m: np.ndarray
    T_level_world: np.ndarray


def geo_reference(frame: str, T_c0f_level: np.ndarray | None,
                  gps: GpsFixes | None) -> GeoReference | None:
    """The :class:`GeoReference` of a run's output ``frame`` (see :func:`register_truths`).

    None when the dataset has no GPS (no level frame on the Earth) or the output frame is
    cam0_first without a registration to the level frame (``T_c0f_level`` None).

    Raises
    ------
    FusionError : the first fix is not the level frame's origin (``gps.p_enu_m[0]`` != 0).
    """
    if gps is None or len(gps) == 0:
        return None
    if float(np.max(np.abs(gps.p_enu_m[0]))) > 1e-6:
        raise FusionError(f"geo_reference: the first fix is not the level origin "
                          f"(p_enu_m[0] = {gps.p_enu_m[0].tolist()} m)")
    if frame == "level":
        T = np.eye(4)
    elif T_c0f_level is None:
        return None
    else:
        T = inv_T(np.asarray(T_c0f_level, dtype=float))
    return GeoReference(np.array(gps.lla_deg_deg_m[0], dtype=float), T)


def world_to_lla(p_world_m: np.ndarray, geo: GeoReference) -> np.ndarray:
    """(N, 3) positions of the output frame (m) -> (N, 3) latitude, longitude (deg), alt (m).

    Exact inverse of the loaders' ``lla_to_level_m`` for a track already in the level frame
    (a fix maps back to its own latitude and longitude).
    """
    p = np.atleast_2d(np.asarray(p_world_m, dtype=float))
    T = geo.T_level_world
    return level_m_to_lla(p @ T[:3, :3].T + T[:3, 3], geo.origin_lla_deg_deg_m)
