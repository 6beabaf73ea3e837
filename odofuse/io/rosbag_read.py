"""Read ROS 1 ``.bag`` files and ROS 2 bags (sqlite3, MCAP) with ``rosbags`` (no ROS install).

Every reader returns header stamps (int nanoseconds), never record times (except for a
speed without a header, :func:`read_speed`), and NumPy arrays in the units of the message.
A bag is a ROS 1 ``.bag`` file or a ROS 2 bag folder (holding ``metadata.yaml`` and its
``.db3``/``.mcap`` files); a ``.db3``/``.mcap`` file given alone stands for its folder.
Errors name the bag and the topic.

Messages read: ``sensor_msgs/Image`` (mono8, bgr8, rgb8) and ``CompressedImage``
(:class:`BagImageReader`, one message at a time), ``CameraInfo`` (:func:`read_camera_info`),
``tf2_msgs/TFMessage`` on ``/tf_static`` (:func:`read_static_transforms`),
``sensor_msgs/Imu`` (:func:`read_imu`), ``NavSatFix`` (:func:`read_navsatfix`),
``geometry_msgs/TwistStamped``, ``TwistWithCovarianceStamped`` or ``std_msgs/Float64``,
``Float32`` (:func:`read_speed`) and, as truth, ``PoseStamped``,
``nav_msgs/Odometry`` or ``NavSatFix`` (:func:`read_truth`).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.errors import ConfigError, DataFormatError

_log = logging.getLogger("odofuse")

__all__ = ["IMAGE_TYPES", "BagImageReader", "NavSatFixes", "Truth", "bag_files",
           "bag_fingerprint", "bag_topics", "open_bag", "read_camera_info", "read_image_index",
           "read_imu", "read_navsatfix", "read_speed", "read_static_transforms", "read_truth"]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
_SPEED_TYPES = ("geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/TwistWithCovarianceStamped",
                "std_msgs/msg/Float64", "std_msgs/msg/Float32")
_TRUTH_TYPES = ("geometry_msgs/msg/PoseStamped", "nav_msgs/msg/Odometry",
                "sensor_msgs/msg/NavSatFix")


# ------------------------------------------------------------------------------- bags
def _bag_path(path: Path) -> Path:
    """The path ``AnyReader`` opens: a ``.bag`` file or a ROS 2 bag folder."""
    path = Path(path)
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        path = path.parent
    if path.is_file() and path.suffix == ".bag":
        return path
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise DataFormatError("not a ROS 2 bag folder (no metadata.yaml)", path)
        return path
    if not path.exists():
        raise DataFormatError("no such ROS bag (a ROS 1 .bag file or a ROS 2 bag folder)", path)
    raise DataFormatError("not a ROS bag: expected a .bag file (ROS 1) or a bag folder "
                          "with metadata.yaml (ROS 2)", path)


def bag_files(path: Path) -> list[Path]:
    """The files holding the bag's data: the ``.bag`` itself, or the ROS 2 folder's
    ``metadata.yaml`` and storage files (sorted)."""
    p = _bag_path(path)
    if p.is_file():
        return [p]
    return [p / "metadata.yaml"] + sorted(f for f in p.iterdir()
                                          if f.suffix in (".db3", ".mcap", ".zstd"))


def bag_fingerprint(path: Path) -> str:
    """sha256 over the names and content of :func:`bag_files` (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    for f in bag_files(path):
        h.update(f.name.encode() + b"\0")
        inner = hashlib.sha256()
        with f.open("rb") as fh:
            while block := fh.read(1 << 20):
                inner.update(block)
        h.update(inner.digest())
    return h.hexdigest()


@contextmanager
def open_bag(path: Path) -> Iterator[Any]:
    """An open ``rosbags.highlevel.AnyReader`` on the bag (types from the bag, else the
    ROS 1 Noetic / ROS 2 Humble typestore); a bag it cannot open is a DataFormatError."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    p = _bag_path(path)
    store = get_typestore(Stores.ROS1_NOETIC if p.suffix == ".bag" else Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([p], default_typestore=store)
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as exc:
        raise DataFormatError(f"cannot open the ROS bag: {exc}", p) from exc
    try:
        yield reader
    finally:
        reader.close()


def bag_topics(reader: Any) -> dict[str, str]:
    """``{topic: message type}`` of an open bag (ROS 2 type names, ``sensor_msgs/msg/Imu``)."""
    return {c.topic: c.msgtype for c in reader.connections}


def _connections(reader: Any, topic: str, types: tuple[str, ...], where: Path) -> list[Any]:
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        raise DataFormatError(f"topic {topic} not in the bag; it has: "
                              + ", ".join(sorted(bag_topics(reader))), where)
    bad = sorted({c.msgtype for c in conns if c.msgtype not in types})
    if bad:
        raise DataFormatError(f"topic {topic} is {', '.join(bad)}, expected "
                              + " or ".join(types), where)
    return conns


def _messages(reader: Any, topic: str, types: tuple[str, ...],
              where: Path) -> Iterator[tuple[int, str, Any]]:
    """``(record time ns, type, message)`` of every message on ``topic``, in record order."""
    conns = _connections(reader, topic, types, where)
    for conn, t_rec, raw in reader.messages(connections=conns):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:  # a truncated or foreign record
            raise DataFormatError(f"topic {topic}: message at record time {t_rec} ns cannot "
                                  f"be decoded: {exc}", where) from exc
        yield t_rec, conn.msgtype, msg


def _stamp_ns(msg: Any) -> int:
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(getattr(stamp, "nanosec", 0))


def _field(msg: Any, *names: str) -> Any:
    """The first of ``names`` the message has (ROS 1 ``P`` vs ROS 2 ``p``)."""
    for n in names:
        if hasattr(msg, n):
            return getattr(msg, n)
    raise AttributeError(names[0])


def _xyz(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


BAD_SAMPLE_POLICIES = ("error", "skip")
"""Values of ``on_bad`` (config key ``dataset.on_bad_sample``)."""


def _check_policy(on_bad: str) -> None:
    if on_bad not in BAD_SAMPLE_POLICIES:
        raise ConfigError(f"dataset.on_bad_sample: {on_bad!r} is not 'error' or 'skip'")


def _increasing(t_ns: np.ndarray, topic: str, where: Path, on_bad: str = "error",
                ok: np.ndarray | None = None) -> np.ndarray:
    """Indexes that sort the messages by header stamp.

    A repeated stamp, or a message whose ``ok`` entry is False (non-finite values), is a
    DataFormatError naming the topic with ``on_bad="error"``; with ``"skip"`` it is left
    out (the first of a repeated stamp kept) and counted in a warning."""
    _check_policy(on_bad)
    order = np.argsort(t_ns, kind="stable")
    if ok is not None and not np.all(ok):
        k = int(np.flatnonzero(~ok)[0])
        if on_bad == "error":
            raise DataFormatError(f"topic {topic}: non-finite values in message {k}", where)
        _log.warning("%s: topic %s: %d messages with non-finite values skipped "
                     "(dataset.on_bad_sample=skip)", where, topic, int((~ok).sum()))
        order = order[ok[order]]
    t = t_ns[order]
    rep = np.diff(t) <= 0
    if len(t) > 1 and np.any(rep):
        k = int(np.argmax(rep))
        if on_bad == "error":
            raise DataFormatError(f"topic {topic}: two messages share the header stamp "
                                  f"{t[k]} ns (dataset.on_bad_sample=skip keeps the first)",
                                  where)
        _log.warning("%s: topic %s: %d messages with a repeated header stamp skipped "
                     "(dataset.on_bad_sample=skip)", where, topic, int(rep.sum()))
        order = order[np.concatenate([[True], ~rep])]
    return order


# ---------------------------------------------------------------------------- sensors
def read_imu(reader: Any, topic: str, where: Path, on_bad: str = "error"
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t_ns (N,), accel_mps2 (N, 3), gyro_radps (N, 3))`` of ``sensor_msgs/Imu``
    (REP-103/145: the IMU's own axes), sorted by header stamp."""
    rows = [(_stamp_ns(m), _xyz(m.linear_acceleration), _xyz(m.angular_velocity))
            for _, _, m in _messages(reader, topic, ("sensor_msgs/msg/Imu",), where)]
    if not rows:
        raise DataFormatError(f"topic {topic}: no messages", where)
    t = np.array([r[0] for r in rows], dtype=np.int64)
    acc = np.array([r[1] for r in rows], dtype=float)
    gyr = np.array([r[2] for r in rows], dtype=float)
    order = _increasing(t, topic, where, on_bad, ok=None if on_bad == "error"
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
    for _, _, m in _messages(reader, topic, ("sensor_msgs/msg/NavSatFix",), where):
        if int(m.status.status) < 0:  # STATUS_NO_FIX
            no_fix += 1
            pos = [float(m.latitude), float(m.longitude), float(m.altitude)]
            if np.all(np.isfinite(pos)):
                nf_t.append(_stamp_ns(m))
                nf_lla.append(pos)
            continue
        t.append(_stamp_ns(m))
        lla.append([float(m.latitude), float(m.longitude), float(m.altitude)])
        cov.append(np.asarray(m.position_covariance, dtype=float).reshape(3, 3))
        known.append(int(m.position_covariance_type) > 0)
    t_ns = np.array(t, dtype=np.int64)
    lla_all = np.array(lla, dtype=float).reshape(-1, 3)
    order = _increasing(t_ns, topic, where, on_bad,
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
    return _stamp_ns(m), float(tw.linear.x)


def read_speed(reader: Any, topic: str, where: Path, on_bad: str = "error"
               ) -> tuple[np.ndarray, np.ndarray]:
    """``(t_ns (N,), forward speed m/s (N,))``, sorted by time: ``twist.linear.x`` of
    ``geometry_msgs/TwistStamped`` or ``TwistWithCovarianceStamped`` at its header stamp,
    or ``data`` of ``std_msgs/Float64`` or ``Float32`` (a CAN speed without a header) at
    its record time, the time the recorder received it (a bus or driver delay is kept)."""
    rows = [_speed_row(t_rec, typ, m) for t_rec, typ, m in
            _messages(reader, topic, _SPEED_TYPES, where)]
    t = np.array([r[0] for r in rows], dtype=np.int64)
    v_all = np.array([r[1] for r in rows], dtype=float)
    order = _increasing(t, topic, where, on_bad,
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
    msgtype = _connections(reader, topic, _TRUTH_TYPES, where)[0].msgtype
    if msgtype == "sensor_msgs/msg/NavSatFix":
        fixes = read_navsatfix(reader, topic, where, on_bad)
        return Truth(fixes.t_ns, "lla", fixes.lla_deg_deg_m, None, "")
    t, p, q, frame = [], [], [], ""
    for _, typ, m in _messages(reader, topic, _TRUTH_TYPES, where):
        pose = m.pose.pose if typ == "nav_msgs/msg/Odometry" else m.pose
        t.append(_stamp_ns(m))
        p.append(_xyz(pose.position))
        o = pose.orientation
        q.append([float(o.x), float(o.y), float(o.z), float(o.w)])
        frame = str(m.header.frame_id)
    t_ns = np.array(t, dtype=np.int64)
    order = _increasing(t_ns, topic, where, on_bad)
    p_a = np.array(p, dtype=float).reshape(-1, 3)[order]
    q_a = np.array(q, dtype=float).reshape(-1, 4)[order]
    norm = np.linalg.norm(q_a, axis=1)
    if not (np.all(np.isfinite(p_a)) and np.all(np.isfinite(q_a)) and np.all(norm > 0.5)):
        raise DataFormatError(f"topic {topic}: non-finite pose or zero quaternion", where)
    return Truth(t_ns[order], "pose", p_a, q_a / norm[:, None], frame)


# ------------------------------------------------------------------------ calibration
def read_camera_info(reader: Any, topic: str,
                     where: Path) -> tuple[np.ndarray, tuple[int, int], str]:
    """``(P (3, 4), (width, height), frame_id)`` of the first ``CameraInfo`` on ``topic``."""
    for _, _, m in _messages(reader, topic, ("sensor_msgs/msg/CameraInfo",), where):
        P = np.asarray(_field(m, "p", "P"), dtype=float).reshape(3, 4)
        if not np.all(np.isfinite(P)) or P[0, 0] <= 0 or P[1, 1] <= 0:
            raise DataFormatError(f"topic {topic}: CameraInfo P is not a rectified "
                                  f"projection (fx, fy > 0): {P.tolist()}", where)
        return P, (int(m.width), int(m.height)), str(m.header.frame_id)
    raise DataFormatError(f"topic {topic}: no CameraInfo message", where)


def read_static_transforms(reader: Any, where: Path,
                           topic: str = "/tf_static") -> dict[tuple[str, str], np.ndarray]:
    """``{(parent, child): T_parent_child (4, 4)}`` of every transform on ``/tf_static``
    (empty when the bag has no such topic); a repeated pair keeps its first value."""
    from scipy.spatial.transform import Rotation

    if topic not in bag_topics(reader):
        return {}
    out: dict[tuple[str, str], np.ndarray] = {}
    for _, _, m in _messages(reader, topic, ("tf2_msgs/msg/TFMessage",), where):
        for tf in m.transforms:
            key = (str(tf.header.frame_id).lstrip("/"), str(tf.child_frame_id).lstrip("/"))
            if key in out:
                continue
            r = tf.transform.rotation
            T = np.eye(4)
            T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
            T[:3, 3] = _xyz(tf.transform.translation)
            out[key] = T
    return out


# ------------------------------------------------------------------------------ images
def read_image_index(reader: Any, topic: str, where: Path, on_bad: str = "error"
                     ) -> tuple[np.ndarray, np.ndarray, str, tuple[int, int]]:
    """``(header t_ns (N,), record t_ns (N,), frame_id, (width, height))`` of the image
    messages on ``topic`` in header-stamp order (the pixels are not kept)."""
    from odofuse.vision.image_decode import gray_from_compressed

    stamps, records, frame, size = [], [], "", (0, 0)
    for t_rec, typ, m in _messages(reader, topic, IMAGE_TYPES, where):
        stamps.append(_stamp_ns(m))
        records.append(t_rec)
        if not frame:
            frame = str(m.header.frame_id).lstrip("/")
            if typ == "sensor_msgs/msg/Image":
                size = (int(m.width), int(m.height))
            else:
                img = gray_from_compressed(m.data, f"{where} {topic}")
                size = (img.shape[1], img.shape[0])
    if not stamps:
        raise DataFormatError(f"topic {topic}: no images", where)
    t = np.array(stamps, dtype=np.int64)
    order = _increasing(t, topic, where, on_bad)
    return t[order], np.array(records, dtype=np.int64)[order], frame, size


class BagImageReader:
    """``path -> (H, W) uint8`` for :class:`odofuse.data.sequence.StereoFrames`.

    Each frame's "path" is a key ``<bag>/<topic>/<header stamp ns>`` that maps to the
    image message's topic and record time; the message is read from the bag when asked
    (one open reader per process, reopened after pickling), so memory does not grow
    with the drive's length.
    """

    def __init__(self, bag: Path, keys: dict[Path, tuple[str, int]],
                 rectify: Any = None, cams: dict[str, int] | None = None) -> None:
        self.bag = Path(bag)
        self.keys = keys
        self.rectify = rectify  # odofuse.vision.rectify.Rectification, or None
        self.cams = cams or {}  # topic -> camera index (0 left, 1 right) for rectify
        self._reader: Any = None
        self._ctx: Any = None

    def __getstate__(self) -> dict[str, Any]:
        return {"bag": self.bag, "keys": self.keys, "rectify": self.rectify, "cams": self.cams}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["bag"], state["keys"], state["rectify"],  # type: ignore[misc]
                      state["cams"])

    def _open(self) -> Any:
        if self._reader is None:
            self._ctx = open_bag(self.bag)
            self._reader = self._ctx.__enter__()
        return self._reader

    def __call__(self, path: Path) -> np.ndarray:
        from odofuse.vision.image_decode import gray_from_compressed, gray_from_raw

        if Path(path) not in self.keys:
            raise DataFormatError("no such image in the bag", path)
        topic, t_rec = self.keys[Path(path)]
        reader = self._open()
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=conns, start=t_rec, stop=t_rec + 1):
            msg = reader.deserialize(raw, conn.msgtype)
            if str(path).endswith(f"/{_stamp_ns(msg)}"):
                if conn.msgtype == "sensor_msgs/msg/CompressedImage":
                    img = gray_from_compressed(msg.data, str(path))
                else:
                    img = gray_from_raw(msg.data, int(msg.height), int(msg.width),
                                        int(msg.step), str(msg.encoding), str(path))
                if self.rectify is not None:
                    img = self.rectify.apply(self.cams[topic], img)
                return img
        raise DataFormatError("image message not found in the bag", path)
