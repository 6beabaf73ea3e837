"""A bag's truth on the frame clock: poses (``PoseStamped``, ``Odometry``) or positions
(``NavSatFix``) as a :class:`Trajectory`, and the truth's attitude and velocity as
:class:`OxtsExtra`."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from odofuse.core.geodesy import lla_to_level_m
from odofuse.core.geometry import interpolate_poses, inv_T, rpy_from_rot
from odofuse.core.timing import associate
from odofuse.core.types import StereoCalib, Trajectory
from odofuse.data.sequence import OxtsExtra
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io import rosbag_read as rb

log = logging.getLogger("odofuse")

__all__ = ["truth_extra", "truth_on_frames"]


def _position_truth(tr: rb.Truth, t_s: np.ndarray, t0_ns: int, origin_lla: np.ndarray | None,
                    topic: str, where: Path) -> Trajectory:
    """The level-frame positions of a ``NavSatFix`` truth at the frame times it covers
    (:mod:`odofuse.data.rosbag`); the rotations are the identity: not known."""
    t_tr = (tr.t_ns - t0_ns).astype(float) * 1e-9
    if len(t_tr) < 2:
        raise DataFormatError(f"topic {topic}: {len(t_tr)} truth fixes; need at least 2", where)
    p = lla_to_level_m(tr.p, tr.p[0] if origin_lla is None else origin_lla)
    lo = np.clip(np.searchsorted(t_tr, t_s, side="right") - 1, 0, len(t_tr) - 2)
    gap_s = t_tr[lo + 1] - t_tr[lo]
    ok = (t_s >= t_tr[0]) & (t_s <= t_tr[-1]) & (gap_s <= 2.5 * np.median(np.diff(t_tr)))
    if ok.sum() < 2:
        raise DataFormatError(f"topic {topic}: truth covers {t_tr[0]:.3f}..{t_tr[-1]:.3f} s "
                              f"but the frames {t_s[0]:.3f}..{t_s[-1]:.3f} s", where)
    T = np.tile(np.eye(4), (int(ok.sum()), 1, 1))
    T[:, :3, 3] = np.column_stack([np.interp(t_s[ok], t_tr, p[:, k]) for k in range(3)])
    if origin_lla is None:
        T[:, :3, 3] -= T[0, :3, 3]
    if not ok.all():
        log.warning("topic %s: no truth at %d of %d frames (outside its span or in a gap); "
                    "they are not scored", topic, int((~ok).sum()), len(t_s))
    return Trajectory(t_s[ok], T, "level", "imu")


def truth_on_frames(tr: rb.Truth, t_s: np.ndarray, t0_ns: int, calib: StereoCalib | None,
                    cameras: bool, topic: str, where: Path,
                    origin_lla: np.ndarray | None = None) -> Trajectory | None:
    """The truth ``tr`` at the frame times ``t_s`` (s from the header stamp ``t0_ns``):
    ``T_cam0first_cam0`` through ``calib.T_cam0_imu`` with ``cameras`` (None without that
    calibration), else ``T_level_imu``; a ``NavSatFix`` truth gives positions only
    (:mod:`odofuse.data.rosbag`)."""
    from scipy.spatial.transform import Rotation

    if tr.kind != "pose":
        if cameras:
            raise ConfigError(f"dataset.topics.truth: {topic} is NavSatFix (positions only), "
                              "but the bag has images and the camera truth needs the "
                              "attitude: give a PoseStamped or Odometry topic, or leave the "
                              "images out (dataset.topics.left=null)")
        return _position_truth(tr, t_s, t0_ns, origin_lla, topic, where)
    assert tr.q_xyzw is not None
    T = np.tile(np.eye(4), (len(tr.t_ns), 1, 1))
    T[:, :3, :3] = Rotation.from_quat(tr.q_xyzw).as_matrix()
    T[:, :3, 3] = tr.p
    t_tr = (tr.t_ns - t0_ns).astype(float) * 1e-9
    if t_s[0] < t_tr[0] - 1e-9 or t_s[-1] > t_tr[-1] + 1e-9:
        raise DataFormatError(f"topic {topic}: truth covers {t_tr[0]:.3f}..{t_tr[-1]:.3f} s "
                              f"but the frames {t_s[0]:.3f}..{t_s[-1]:.3f} s", where)
    T_w_imu = interpolate_poses(t_tr, T, np.clip(t_s, t_tr[0], t_tr[-1])) \
        if len(T) > 1 else T.copy()
    if cameras:
        if calib is None or calib.T_cam0_imu is None:
            return None
        T_c_i = calib.T_cam0_imu
        return Trajectory(t_s - t_s[0], T_c_i @ (inv_T(T_w_imu[0]) @ T_w_imu) @ inv_T(T_c_i),
                          "cam0_first", "cam0")
    T_w_imu[:, :3, 3] -= T_w_imu[0, :3, 3]
    return Trajectory(t_s - t_s[0], T_w_imu, "level", "imu")


def truth_extra(tr: rb.Truth, t_s: np.ndarray, t0_ns: int, filled: np.ndarray,
           tol: float) -> OxtsExtra:
    """Attitude (roll, pitch, yaw) and ENU velocity of the truth on the frame clock.

    Like the IMU sample and the fix of a frame, its attitude is the truth record nearest the
    frame (KITTI's synced OXTS: one record per frame); a frame without one within ``tol``
    takes the truth interpolated to its time. The velocity is the derivative of those
    positions (used only by ``imu.init_source=ground_truth``).
    """
    from scipy.spatial.transform import Rotation

    T = np.tile(np.eye(4), (len(tr.t_ns), 1, 1))
    T[:, :3, :3] = Rotation.from_quat(tr.q_xyzw).as_matrix()
    T[:, :3, 3] = tr.p
    t_tr = (tr.t_ns - t0_ns).astype(float) * 1e-9
    Tq = interpolate_poses(t_tr, T, np.clip(t_s, t_tr[0], t_tr[-1])) if len(T) > 1 else \
        np.repeat(T, len(t_s), axis=0)
    i, k = associate(t_s, t_tr, tol)
    Tq[i] = T[k]
    v = np.gradient(Tq[:, :3, 3], t_s, axis=0) if len(t_s) > 1 else np.zeros((len(t_s), 3))
    return OxtsExtra(rpy_rad=rpy_from_rot(Tq[:, :3, :3]), v_enu_mps=v,
                     filled=filled if filled.any() else None)
