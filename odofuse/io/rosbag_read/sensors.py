"""Sensor and truth messages -> arrays: ``sensor_msgs/Imu``, ``NavSatFix``, a speed
(``TwistStamped``, ``TwistWithCovarianceStamped``, ``std_msgs/Float64``, ``Float32``) and
the truth (``PoseStamped``, ``nav_msgs/Odometry`` or ``NavSatFix``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.errors import DataFormatError
from odofuse.io.rosbag_read.bags import connections, increasing, messages, stamp_ns, xyz

__all__ = ["NavSatFixes", "Truth", "read_imu", "read_navsatfix", "read_speed", "read_truth"]

_SPEED_TYPES = ("geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/TwistWithCovarianceStamped",
                "std_msgs/msg/Float64", "std_msgs/msg/Float32")
_TRUTH_TYPES = ("geometry_msgs/msg/PoseStamped", "nav_msgs/msg/Odometry",
                "sensor_msgs/msg/NavSatFix")


def read_imu(reader: Any, topic: str, where: Path, on_bad: str = "error"
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t_ns (N,), accel_mps2 (N, 3), gyro_radps (N, 3))`` of ``sensor_msgs/Imu``
    (REP-103/145: the IMU's own axes), sorted by header stamp."""
    rows = [(stamp_ns(m), xyz(m.linear_acceleration), xyz(m.angular_velocity))
            for _, _, m in messages(reader, topic, ("sensor_msgs/msg/Imu",), where)]
    if not rows:
        raise DataFormatError(f"topic {topic}: no messages", where)
    t = np.array([r[0] for r in rows], dtype=np.int64)
    acc = np.array([r[1] for r in rows], dtype=float)
    gyr = np.array([r[2] for r in rows], dtype=float)
    order = increasing(t, topic, where, on_bad, ok=None if on_bad == "error"
                        else np.isfinite(np.hstack([acc, gyr])).all(axis=1))
    acc, gyr = acc[order], gyr[order]
    if not (np.all(np.isfinite(acc)) and np.all(np.isfinite(gyr))):
        k = int(np.flatnonzero(~np.isfinite(np.hstack([acc, gyr])).any(axis=1))[0])
        raise DataFormatError(f"topic {topic}: non-finite IMU values at message {k}", where)
    return t[order], acc, gyr


@dataclass(frozen=True)
class NavSatFixes:
    """``sensor_msgs/NavSatFix`` records with a fix (NO_FIX records dropped).

    Attributes
    ----------
    t_ns : (N,) header stamps. lla_deg_deg_m : (N, 3) latitude, longitude, altitude.
    cov_enu_m2 : (N, 3, 3) position covariance in ENU (m^2) where every kept record states
        one (``position_covariance_type`` > 0), else None. n_no_fix : records dropped.
    no_fix_t_ns, no_fix_lla : (M,), (M, 3) the dropped records' stamps and (finite)
        positions, for a loader that must account for them (a logger's filled-in records).
    """

    t_ns: np.ndarray
    lla_deg_deg_m: np.ndarray
    cov_enu_m2: np.ndarray | None
    n_no_fix: int
    no_fix_t_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    no_fix_lla: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def read_navsatfix(reader: Any, topic: str, where: Path, on_bad: str = "error"
                   ) -> NavSatFixes:
    """The fixes of ``topic`` (:class:`NavSatFixes`), sorted by header stamp.

    ``position_covariance`` is row-major 3x3 in ENU (east, north, up), the NavSatFix
    convention, which is odofuse's ``cov_enu_m2`` as it is.
    """
    t, lla, cov, known, no_fix = [], [], [], [], 0
    nf_t, nf_lla = [], []
    for _, _, m in messages(reader, topic, ("sensor_msgs/msg/NavSatFix",), where):
        if int(m.status.status) < 0:  # STATUS_NO_FIX
            no_fix += 1
            pos = [float(m.latitude), float(m.longitude), float(m.altitude)]
            if np.all(np.isfinite(pos)):
                nf_t.append(stamp_ns(m))
                nf_lla.append(pos)
            continue
        t.append(stamp_ns(m))
        lla.append([float(m.latitude), float(m.longitude), float(m.altitude)])
        cov.append(np.asarray(m.position_covariance, dtype=float).reshape(3, 3))
        known.append(int(m.position_covariance_type) > 0)
    t_ns = np.array(t, dtype=np.int64)
    lla_all = np.array(lla, dtype=float).reshape(-1, 3)
    order = increasing(t_ns, topic, where, on_bad,
                        ok=None if on_bad == "error" else np.isfinite(lla_all).all(axis=1))
    lla_a = lla_all[order]
    if not np.all(np.isfinite(lla_a)):
        k = int(np.flatnonzero(~np.isfinite(lla_a).any(axis=1))[0])
        raise DataFormatError(f"topic {topic}: non-finite position in fix {k} (status is "
                              "not NO_FIX)", where)
    cov_a = None
    if known and all(known):
        cov_a = np.array(cov, dtype=float)[order]
        if not np.all(np.isfinite(cov_a)):
            raise DataFormatError(f"topic {topic}: non-finite position_covariance", where)
    return NavSatFixes(t_ns[order], lla_a, cov_a, no_fix, np.array(nf_t, dtype=np.int64),
                       np.array(nf_lla, dtype=float).reshape(-1, 3))


def _speed_row(t_rec: int, typ: str, m: Any) -> tuple[int, float]:
    if typ.startswith("std_msgs/"):
        return t_rec, float(m.data)
    tw = m.twist.twist if typ.endswith("WithCovarianceStamped") else m.twist
    return stamp_ns(m), float(tw.linear.x)


def read_speed(reader: Any, topic: str, where: Path, on_bad: str = "error"
               ) -> tuple[np.ndarray, np.ndarray]:
    """``(t_ns (N,), forward speed m/s (N,))``, sorted by time: ``twist.linear.x`` of
    ``geometry_msgs/TwistStamped`` or ``TwistWithCovarianceStamped`` at its header stamp,
    or ``data`` of ``std_msgs/Float64`` or ``Float32`` (a CAN speed without a header) at
    its record time, the time the recorder received it (a bus or driver delay is kept)."""
    rows = [_speed_row(t_rec, typ, m) for t_rec, typ, m in
            messages(reader, topic, _SPEED_TYPES, where)]
    t = np.array([r[0] for r in rows], dtype=np.int64)
    v_all = np.array([r[1] for r in rows], dtype=float)
    order = increasing(t, topic, where, on_bad,
                        ok=None if on_bad == "error" else np.isfinite(v_all))
    v = v_all[order]
    if not np.all(np.isfinite(v)):
        raise DataFormatError(f"topic {topic}: non-finite speed", where)
    return t[order], v


@dataclass(frozen=True)
class Truth:
    """Reference poses or positions of one topic.

    Attributes
    ----------
    t_ns : (N,) header stamps. kind : ``"pose"`` (PoseStamped, Odometry) or ``"lla"``.
    p : (N, 3) positions (m, in the message's frame) or latitude, longitude, altitude.
    q_xyzw : (N, 4) orientations (kind ``"pose"``), else None. frame_id : the header's.
    """

    t_ns: np.ndarray
    kind: str
    p: np.ndarray
    q_xyzw: np.ndarray | None
    frame_id: str


def read_truth(reader: Any, topic: str, where: Path, on_bad: str = "error") -> Truth:
    """Truth of ``topic``: ``PoseStamped`` or ``Odometry`` poses, or ``NavSatFix``
    positions (NO_FIX dropped), sorted by header stamp."""
    msgtype = connections(reader, topic, _TRUTH_TYPES, where)[0].msgtype
    if msgtype == "sensor_msgs/msg/NavSatFix":
        fixes = read_navsatfix(reader, topic, where, on_bad)
        return Truth(fixes.t_ns, "lla", fixes.lla_deg_deg_m, None, "")
    t, p, q, frame = [], [], [], ""
    for _, typ, m in messages(reader, topic, _TRUTH_TYPES, where):
        pose = m.pose.pose if typ == "nav_msgs/msg/Odometry" else m.pose
        t.append(stamp_ns(m))
        p.append(xyz(pose.position))
        o = pose.orientation
        q.append([float(o.x), float(o.y), float(o.z), float(o.w)])
        frame = str(m.header.frame_id)
    t_ns = np.array(t, dtype=np.int64)
    order = increasing(t_ns, topic, where, on_bad)
    p_a = np.array(p, dtype=float).reshape(-1, 3)[order]
    q_a = np.array(q, dtype=float).reshape(-1, 4)[order]
    norm = np.linalg.norm(q_a, axis=1)
    if not (np.all(np.isfinite(p_a)) and np.all(np.isfinite(q_a)) and np.all(norm > 0.5)):
        raise DataFormatError(f"topic {topic}: non-finite pose or zero quaternion", where)
    return Truth(t_ns[order], "pose", p_a, q_a / norm[:, None], frame)
