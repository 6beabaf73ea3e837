"""Write a KITTI raw synced drive as a ROS bag in kitti2bag's layout (ROS 1, ROS 2 sqlite3
or MCAP), with ``rosbags``: no ROS install; and sensor streams at their own rates as a car
log's bag (:func:`write_sensor_bag`).

Topics and frames are kitti2bag's: ``/kitti/camera_gray_{left,right}/{image_raw,camera_info}``
(mono8; frames ``camera_gray_left``/``camera_gray_right``; ``P`` = ``P_rect_0X``),
``/kitti/oxts/imu`` (``imu_link``), ``/kitti/oxts/gps/fix``, ``/kitti/oxts/gps/vel``
(``twist.linear`` = vf, vl, vu; ``twist.angular`` = wf, wl, wu) and ``/tf_static``
(``imu_link -> camera_gray_left`` = ``inv(T_cam0_imu)``). Header stamps keep the
nanoseconds of the drive's ``timestamps.txt`` (cameras from ``image_0X``, the rest from
``oxts``), and the record time is the header stamp.

Two differences from kitti2bag, so that a bag reads back as odofuse reads the folders:
the IMU message carries the OXTS body-axis values ``ax, ay, az`` / ``wx, wy, wz`` (the
axes odofuse reads from KITTI; kitti2bag writes the forward-left-up ``af, al, au`` /
``wf, wl, wu``), and records the logger filled in (OXTS modes -1) are NavSatFix
``STATUS_NO_FIX``. It also writes the OXTS pose ``T_level_imu`` (devkit Mercator level
frame about the first record; kitti2bag has it only on ``/tf``) as
``geometry_msgs/PoseStamped`` on ``/kitti/oxts/pose``, the truth topic.

Rotations travel as quaternions, so a matrix that is not exactly orthonormal would come
back as its nearest rotation; the KITTI reader already keeps that nearest rotation of its
``T_cam0_imu`` (:func:`odofuse.io.kitti.T_cam0_imu_from_raw`), so a bag's extrinsics are
the folders' to float rounding.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.geodesy import oxts_to_T_level_imu
from odofuse.core.geometry import inv_T
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io import kitti

__all__ = ["SPEED_TYPES", "STORAGES", "write_kitti_raw_bag", "write_sensor_bag"]

STORAGES = ("rosbag1", "sqlite3", "mcap")
SPEED_TYPES = ("geometry_msgs/msg/TwistStamped", "std_msgs/msg/Float64")
"""Message types :func:`write_sensor_bag` writes the forward speed as."""


class _Msgs:
    """Message constructors of one typestore (ROS 1 Noetic or ROS 2 Humble)."""

    def __init__(self, ros1: bool) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if "tf2_msgs/msg/TFMessage" not in self.store.types:  # not in the Noetic store
            from rosbags.typesys import get_types_from_msg

            self.store.register(get_types_from_msg(
                "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
        self.T = self.store.types

    def header(self, t_ns: int, frame: str) -> Any:
        stamp = self.T["builtin_interfaces/msg/Time"](sec=int(t_ns // 1_000_000_000),
                                                     nanosec=int(t_ns % 1_000_000_000))
        kw = {"seq": 0} if self.ros1 else {}
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **kw)

    def vec(self, v: np.ndarray) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def quat(self, R: np.ndarray) -> Any:
        from scipy.spatial.transform import Rotation

        x, y, z, w = Rotation.from_matrix(R).as_quat()
        return self.T["geometry_msgs/msg/Quaternion"](x=float(x), y=float(y), z=float(z),
                                                      w=float(w))

    def serialize(self, msg: Any) -> bytes:
        if self.ros1:
            return bytes(self.store.serialize_ros1(msg, msg.__msgtype__))
        return bytes(self.store.serialize_cdr(msg, msg.__msgtype__))

    def image(self, t_ns: int, frame: str, img: np.ndarray) -> Any:
        h, w = img.shape
        return self.T["sensor_msgs/msg/Image"](
            header=self.header(t_ns, frame), height=h, width=w, encoding="mono8",
            is_bigendian=0, step=w, data=np.ascontiguousarray(img, dtype=np.uint8).ravel())

    def camera_info(self, t_ns: int, frame: str, P: np.ndarray, size: tuple[int, int]) -> Any:
        roi = self.T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0,
                                                         width=0, do_rectify=False)
        mats = {"d": np.zeros(5), "k": np.asarray(P)[:, :3].ravel().astype(float),
                "r": np.eye(3).ravel(), "p": np.asarray(P, dtype=float).ravel()}
        if self.ros1:
            mats = {k.upper(): v for k, v in mats.items()}
        return self.T["sensor_msgs/msg/CameraInfo"](
            header=self.header(t_ns, frame), height=int(size[1]), width=int(size[0]),
            distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi, **mats)

    def imu(self, t_ns: int, accel_mps2: np.ndarray, gyro_radps: np.ndarray,
            R_level_imu: np.ndarray | None, frame: str = "imu_link") -> Any:
        """``sensor_msgs/Imu``; without ``R_level_imu`` the orientation is not provided
        (REP-145: ``orientation_covariance[0] = -1``, identity quaternion)."""
        ori_cov = np.zeros(9)
        if R_level_imu is None:
            ori_cov[0] = -1.0
        return self.T["sensor_msgs/msg/Imu"](
            header=self.header(t_ns, frame),
            orientation=self.quat(np.eye(3) if R_level_imu is None else R_level_imu),
            orientation_covariance=ori_cov, angular_velocity=self.vec(gyro_radps),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=self.vec(accel_mps2),
            linear_acceleration_covariance=np.zeros(9))

    def fix(self, t_ns: int, lla: np.ndarray, no_fix: bool, frame: str = "imu_link") -> Any:
        """``sensor_msgs/NavSatFix`` without a covariance (``position_covariance_type`` 0)."""
        S: Any = self.T["sensor_msgs/msg/NavSatStatus"]
        status = S(status=S.STATUS_NO_FIX if no_fix else S.STATUS_FIX, service=S.SERVICE_GPS)
        return self.T["sensor_msgs/msg/NavSatFix"](
            header=self.header(t_ns, frame), status=status, latitude=float(lla[0]),
            longitude=float(lla[1]), altitude=float(lla[2]), position_covariance=np.zeros(9),
            position_covariance_type=0)

    def twist(self, t_ns: int, linear: np.ndarray, angular: np.ndarray,
              frame: str = "imu_link") -> Any:
        tw = self.T["geometry_msgs/msg/Twist"](linear=self.vec(linear), angular=self.vec(angular))
        return self.T["geometry_msgs/msg/TwistStamped"](header=self.header(t_ns, frame),
                                                        twist=tw)

    def pose(self, t_ns: int, T: np.ndarray) -> Any:
        p = T[:3, 3]
        pos = self.T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2]))
        return self.T["geometry_msgs/msg/PoseStamped"](
            header=self.header(t_ns, "world"),
            pose=self.T["geometry_msgs/msg/Pose"](position=pos, orientation=self.quat(T[:3, :3])))

    def tf_static(self, t_ns: int, items: list[tuple[str, str, np.ndarray]]) -> Any:
        out = []
        for parent, child, T in items:
            tr = self.T["geometry_msgs/msg/Transform"](translation=self.vec(T[:3, 3]),
                                                       rotation=self.quat(T[:3, :3]))
            out.append(self.T["geometry_msgs/msg/TransformStamped"](
                header=self.header(t_ns, parent), child_frame_id=child, transform=tr))
        return self.T["tf2_msgs/msg/TFMessage"](transforms=out)


def _remove(out: Path) -> None:
    """Remove a half-written bag (a ROS 2 folder or a ROS 1 file)."""
    if out.is_dir():
        shutil.rmtree(out, ignore_errors=True)
    elif out.exists():
        out.unlink()


def _open_writer(out: Path, storage: str) -> Any:
    if storage == "rosbag1":
        from rosbags.rosbag1 import Writer as Writer1

        return Writer1(out)
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    return Writer2(out, version=8, storage_plugin=plugin)


def write_kitti_raw_bag(root: Path, date: str, drive: str, out: Path,
                        storage: str = "rosbag1", images: bool = True) -> Path:
    """Write drive ``root/<date>/<date>_drive_<drive>_sync`` as a bag at ``out``.

    Parameters
    ----------
    storage : ``rosbag1`` (``out`` a ``.bag`` file), ``sqlite3`` or ``mcap`` (``out`` a
        ROS 2 bag folder). images : write the stereo images, camera info and
        ``/tf_static`` where the drive has image folders.

    Returns
    -------
    ``out``. A failed write leaves nothing at ``out``.
    """
    if storage not in STORAGES:
        raise ConfigError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
    date_dir = Path(root) / date
    drive_dir = date_dir / f"{date}_drive_{drive}_sync"
    oxts_dir = drive_dir / "oxts"
    rec = kitti.read_oxts(oxts_dir)
    t_oxts = kitti.read_raw_timestamps_ns(oxts_dir / "timestamps.txt")
    if len(t_oxts) != len(rec):
        raise DataFormatError(f"{len(t_oxts)} timestamps but {len(rec)} records",
                              oxts_dir / "timestamps.txt")
    cams = images and (drive_dir / "image_00").is_dir() and (drive_dir / "image_01").is_dir()
    out = Path(out)
    if out.exists():
        raise DataFormatError("exists already; not overwriting", out)
    msgs = _Msgs(storage == "rosbag1")
    T_level_imu = oxts_to_T_level_imu(rec[:, 0:3], rec[:, 3:6])
    filled = np.any(rec[:, 27:30] < 0, axis=1)
    try:
        with _open_writer(out, storage) as w:
            def conn(topic: str, typ: str) -> Any:
                return w.add_connection(topic, typ, typestore=msgs.store)

            c_imu = conn("/kitti/oxts/imu", "sensor_msgs/msg/Imu")
            c_fix = conn("/kitti/oxts/gps/fix", "sensor_msgs/msg/NavSatFix")
            c_vel = conn("/kitti/oxts/gps/vel", "geometry_msgs/msg/TwistStamped")
            c_pose = conn("/kitti/oxts/pose", "geometry_msgs/msg/PoseStamped")
            for k, t in enumerate(t_oxts):
                t = int(t)
                w.write(c_imu, t, msgs.serialize(msgs.imu(t, rec[k, 11:14], rec[k, 17:20],
                                                          T_level_imu[k, :3, :3])))
                w.write(c_fix, t, msgs.serialize(msgs.fix(t, rec[k, 0:3], bool(filled[k]))))
                w.write(c_vel, t, msgs.serialize(msgs.twist(t, rec[k, 8:11], rec[k, 20:23])))
                w.write(c_pose, t, msgs.serialize(msgs.pose(t, T_level_imu[k])))
            if cams:
                _write_cameras(w, conn, msgs, date_dir, drive_dir, int(t_oxts[0]))
    except BaseException:
        _remove(out)
        raise
    return out


def _write_cameras(w: Any, conn: Any, msgs: _Msgs, date_dir: Path, drive_dir: Path,
                   t_first_ns: int) -> None:
    from odofuse.vision.image_io import read_gray

    cal = kitti.read_cam_to_cam(date_dir / "calib_cam_to_cam.txt")
    calib = kitti.read_raw_calib(date_dir)
    if calib.T_cam0_imu is None:
        raise ValueError(f"{date_dir}: no camera-IMU extrinsics (calib_imu_to_velo.txt)")
    c_tf = conn("/tf_static", "tf2_msgs/msg/TFMessage")
    w.write(c_tf, t_first_ns, msgs.serialize(msgs.tf_static(
        t_first_ns, [("imu_link", "camera_gray_left", inv_T(calib.T_cam0_imu))])))
    for cam, side, P in ((0, "left", cal.P_rect_00), (1, "right", cal.P_rect_01)):
        frame = f"camera_gray_{side}"
        folder = drive_dir / f"image_{cam:02d}"
        t_ns = kitti.read_raw_timestamps_ns(folder / "timestamps.txt")
        files = kitti.list_files(folder / "data", ".png")
        if len(files) != len(t_ns):
            raise DataFormatError(f"{len(t_ns)} timestamps but {len(files)} images",
                                  folder / "timestamps.txt")
        c_img = conn(f"/kitti/{frame}/image_raw", "sensor_msgs/msg/Image")
        c_info = conn(f"/kitti/{frame}/camera_info", "sensor_msgs/msg/CameraInfo")
        for t, f in zip(t_ns, files):
            t = int(t)
            img = read_gray(f)
            w.write(c_img, t, msgs.serialize(msgs.image(t, frame, img)))
            w.write(c_info, t, msgs.serialize(msgs.camera_info(t, frame, P, cal.image_size_px)))


def write_sensor_bag(out: Path, topics: Mapping[str, str], storage: str = "mcap", *,
                     imu: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                     gnss: tuple[np.ndarray, np.ndarray] | None = None,
                     speed: tuple[np.ndarray, np.ndarray] | None = None,
                     truth: tuple[np.ndarray, np.ndarray] | None = None,
                     speed_type: str = SPEED_TYPES[0]) -> Path:
    """Write sensor streams without images as a bag at ``out``, each at its own rate.

    Parameters
    ----------
    topics : ``{"imu", "gnss", "speed", "truth"}`` -> topic of each stream given.
    imu : ``(t_ns (N,), accel_mps2 (N, 3), gyro_radps (N, 3))``: ``sensor_msgs/Imu``
        without orientation (REP-145 ``orientation_covariance[0] = -1``).
    gnss, truth : ``(t_ns (M,), lla (M, 3))``: ``NavSatFix`` with ``STATUS_FIX`` and no
        covariance (``position_covariance_type`` 0), frames ``gps`` and ``ground_truth``.
    speed : ``(t_ns (K,), forward speed m/s (K,))`` as ``speed_type``: ``TwistStamped``
        (``twist.linear.x``) or ``std_msgs/Float64`` (no header: the record time is ``t_ns``).
    storage : as :func:`write_kitti_raw_bag`.

    Returns
    -------
    ``out``. The record time of a message is its header stamp; messages are written in
    record-time order. A failed write leaves nothing at ``out``.
    """
    if storage not in STORAGES:
        raise ConfigError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
    if speed_type not in SPEED_TYPES:
        raise ConfigError(f"speed_type: {speed_type!r} is not one of {', '.join(SPEED_TYPES)}")
    out = Path(out)
    if out.exists():
        raise DataFormatError("exists already; not overwriting", out)
    msgs = _Msgs(storage == "rosbag1")
    Float: Any = msgs.T["std_msgs/msg/Float64"]
    zero = np.zeros(3)
    builders: dict[str, tuple[str, Any]] = {
        "imu": ("sensor_msgs/msg/Imu", lambda t, a, g: msgs.imu(t, a, g, None)),
        "gnss": ("sensor_msgs/msg/NavSatFix", lambda t, lla: msgs.fix(t, lla, False, "gps")),
        "truth": ("sensor_msgs/msg/NavSatFix",
                  lambda t, lla: msgs.fix(t, lla, False, "ground_truth")),
        "speed": (speed_type, (lambda t, v: Float(data=float(v))) if "Float" in speed_type
                  else (lambda t, v: msgs.twist(t, np.array([v, 0.0, 0.0]), zero, "base_link"))),
    }
    streams = {"imu": imu, "gnss": gnss, "speed": speed, "truth": truth}
    try:
        with _open_writer(out, storage) as w:
            records: list[tuple[int, int, Any, tuple[Any, ...]]] = []
            for key, data in streams.items():
                if data is None:
                    continue
                typ, build = builders[key]
                c = w.add_connection(topics[key], typ, typestore=msgs.store)
                t_ns = np.asarray(data[0], dtype=np.int64)
                for k, t in enumerate(t_ns):
                    records.append((int(t), len(records), (c, build),
                                    tuple(np.asarray(d)[k] for d in data[1:])))
            for t, _, (c, build), values in sorted(records, key=lambda r: r[:2]):
                w.write(c, t, msgs.serialize(build(t, *values)))
    except BaseException:
        _remove(out)
        raise
    return out
