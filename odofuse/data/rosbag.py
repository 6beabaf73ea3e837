"""ROS bag loader: a ROS 1 ``.bag`` or ROS 2 bag (sqlite3, MCAP) -> :class:`Sequence`.

A :class:`Sequence` holds one timestamp per frame, the layout of KITTI raw's synced data
(one IMU/GPS record per camera frame). A bag's streams run at their own rates, so:

- the frame clock is the left camera's header stamps when the bag has images (left and
  right paired by :func:`odofuse.core.timing.associate`), else the IMU's, else the GNSS's;
- the IMU samples, GNSS fixes and speeds are put on the frame clock by
  :func:`~odofuse.core.timing.associate` (nearest header stamp within half the median
  frame interval, one-to-one): a 100 Hz IMU is decimated to the camera rate, and a frame
  without an IMU sample (when the IMU is read) is left out;
- the truth (``PoseStamped``/``Odometry``, the pose of the IMU in an ENU world frame) is
  interpolated to the frame times; with cameras it becomes ``T_cam0first_cam0`` through
  ``T_cam0_imu``, without it is ``T_level_imu`` with its origin at the first frame. Where
  every frame has a fix, the truth's attitude and velocity fill :class:`OxtsExtra`, so
  that the IMU and GPS are scored as on KITTI;
- a ``NavSatFix`` truth (a reference receiver's positions) is put in the level frame of
  the GNSS fixes (the devkit's Mercator about the first fix; about the truth's first
  position where the bag has no fixes) and interpolated linearly to the frame times inside
  its span, leaving out frames in a gap of more than 2.5 of its median intervals. Its
  orientation is not known: the poses carry the identity and
  ``Sequence.truth_has_orientation`` is False, so no rotation figure is computed from it
  and there is no :class:`OxtsExtra`. Without cameras only (the camera truth
  ``T_cam0first_cam0`` needs the attitude).

Calibration: ``CameraInfo`` P of each side (baseline from the right P), ``/tf_static``
for ``T_cam0_imu`` (the chain between the IMU's and the left camera's ``frame_id``), or
Kalibr's ``camchain.yaml`` where the bag has none (an unrectified pinhole-radtan pair is
rectified with OpenCV's ``stereoRectify`` and each image remapped as it is read).
Images are read from the bag one frame at a time
(:class:`odofuse.io.rosbag_read.BagImageReader`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.geodesy import lla_to_level_m
from odofuse.core.geometry import interpolate_poses, inv_T, rpy_from_rot
from odofuse.core.timing import associate
from odofuse.core.types import GpsFixes, ImuSamples, SpeedSamples, StereoCalib, Trajectory
from odofuse.data.sequence import OxtsExtra, Sequence, StereoFrames
from odofuse.errors import ConfigError, DataFormatError, MissingDataError
from odofuse.io import rosbag_read as rb

log = logging.getLogger("odofuse")

__all__ = ["TOPIC_KEYS", "KITTI2BAG_TOPICS", "bag_contents", "load_rosbag", "rosbag_contents"]

TOPIC_KEYS = ("left", "right", "left_info", "right_info", "imu", "gnss", "speed", "truth")
KITTI2BAG_TOPICS = {
    "left": "/kitti/camera_gray_left/image_raw",
    "right": "/kitti/camera_gray_right/image_raw",
    "left_info": "/kitti/camera_gray_left/camera_info",
    "right_info": "/kitti/camera_gray_right/camera_info",
    "imu": "/kitti/oxts/imu",
    "gnss": "/kitti/oxts/gps/fix",
    "speed": "/kitti/oxts/gps/vel",
    "truth": "/kitti/oxts/pose",
}
"""kitti2bag's topic names (``truth``: the OXTS pose, which odofuse's writer adds)."""


def _present(topics: Mapping[str, Any], avail: Mapping[str, str]) -> dict[str, str]:
    return {k: str(topics[k]) for k in TOPIC_KEYS if topics.get(k) and str(topics[k]) in avail}


def bag_contents(path: Path, topics: Mapping[str, Any]) -> tuple[dict[str, str], dict[str, str]]:
    """``(present, bag topics)``: the configured topics found in the bag
    (``{key: topic}``) and every topic of the bag with its type."""
    with rb.open_bag(path) as reader:
        avail = rb.bag_topics(reader)
    return _present(topics, avail), avail


def _tol_s(t_s: np.ndarray) -> float:
    """Half the median interval of the clock ``t_s`` (0.05 s with fewer than two stamps):
    the median, so that a jittery clock (a phone IMU's) does not shrink it."""
    d = np.diff(t_s)
    return 0.5 * float(np.median(d)) if len(d) and np.median(d) > 0 else 0.05


def _chain(tfs: dict[tuple[str, str], np.ndarray], a: str, b: str) -> np.ndarray | None:
    """``T_a_b`` through the static transforms (either direction), or None."""
    edges: dict[str, list[tuple[str, np.ndarray]]] = {}
    for (p, c), T in tfs.items():
        edges.setdefault(p, []).append((c, T))
        edges.setdefault(c, []).append((p, inv_T(T)))
    seen, todo = {a}, [(a, np.eye(4))]
    while todo:
        node, T = todo.pop(0)
        if node == b:
            return T
        for nxt, T_n in edges.get(node, []):
            if nxt not in seen:
                seen.add(nxt)
                todo.append((nxt, T @ T_n))
    return None


def _calibration(reader: Any, present: dict[str, str], where: Path, imu_frame: str,
                 cam_frame: str, size: tuple[int, int],
                 kalibr: Mapping[str, Any]) -> tuple[StereoCalib | None, Any]:
    """``(stereo calibration, rectification or None)``: CameraInfo + ``/tf_static``, else
    Kalibr's camchain (an unrectified pinhole-radtan pair is rectified with OpenCV)."""
    from odofuse.io.kitti import stereo_calib_from_projections

    camchain = kalibr.get("camchain") if kalibr else None
    T_cam0_imu = None
    if imu_frame and cam_frame:
        T_cam0_imu = _chain(rb.read_static_transforms(reader, where), cam_frame, imu_frame)
    if "left_info" in present and "right_info" in present:
        P0, size0, _ = rb.read_camera_info(reader, present["left_info"], where)
        P1, _, _ = rb.read_camera_info(reader, present["right_info"], where)
        if T_cam0_imu is None and camchain:
            from odofuse.io.kalibr import read_camchain_pair

            T_cam0_imu = read_camchain_pair(Path(camchain)).T_cam0_imu
        return stereo_calib_from_projections(P0, P1, size0 if size0[0] > 0 else size,
                                             T_cam0_imu), None
    if not camchain:
        return None, None
    from odofuse.io.kalibr import read_camchain_pair

    pair = read_camchain_pair(Path(camchain))
    if pair.size_px != size:
        raise DataFormatError(f"camchain resolution {pair.size_px} but the bag's images "
                              f"are {size}", camchain)
    if T_cam0_imu is None:
        T_cam0_imu = pair.T_cam0_imu  # the bag's /tf_static wins, Kalibr where it has none
    if not pair.problems():
        return StereoCalib(K=pair.K0, baseline_m=-float(pair.T_cam1_cam0[0, 3]),
                           image_size_px=pair.size_px, T_cam0_imu=T_cam0_imu), None
    from odofuse.vision.rectify import rectify_stereo

    rect = rectify_stereo(pair.K0, pair.D0, pair.K1, pair.D1, pair.size_px, pair.T_cam1_cam0,
                          T_cam0_imu)
    return rect.calib, rect


def _position_truth(tr: rb.Truth, t_s: np.ndarray, t0_ns: int, origin_lla: np.ndarray | None,
                    topic: str, where: Path) -> Trajectory:
    """The level-frame positions of a ``NavSatFix`` truth at the frame times it covers
    (module docstring); the rotations are the identity: not known."""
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


def _truth(tr: rb.Truth, t_s: np.ndarray, t0_ns: int, calib: StereoCalib | None,
           cameras: bool, topic: str, where: Path,
           origin_lla: np.ndarray | None = None) -> Trajectory | None:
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


def load_rosbag(path: Path, topics: Mapping[str, Any], kalibr: Mapping[str, Any] | None = None,
                first: int = 0, last: int | None = None, step: int = 1,
                on_bad_sample: str = "error") -> Sequence:
    """The :class:`Sequence` of a ROS bag (see the module docstring for the frame clock).

    Parameters
    ----------
    path : a ROS 1 ``.bag`` file or a ROS 2 bag folder.
    topics : ``{left, right, left_info, right_info, imu, gnss, speed, truth}`` -> topic
        name or None; a topic not in the bag is absent.
    kalibr : ``{camchain, imu}`` Kalibr files used where the bag has no CameraInfo.
    first, last, step : selection over the frame clock (``last`` inclusive).
    on_bad_sample : ``"error"``: a message with a repeated header stamp or non-finite
        values stops the read, naming the topic; ``"skip"``: it is left out and counted
        in a warning (:data:`odofuse.io.rosbag_read.BAD_SAMPLE_POLICIES`).
    """
    from odofuse.data.loaders import _select

    path = Path(path)
    kalibr = {k: kalibr.get(k) for k in ("camchain", "imu")} if kalibr else {}
    if kalibr.get("imu"):
        from odofuse.io.kalibr import read_kalibr_imu

        read_kalibr_imu(Path(str(kalibr["imu"])))  # validated; its noise figures are not used
    with rb.open_bag(path) as reader:
        present = _present(topics, rb.bag_topics(reader))
        imu = (rb.read_imu(reader, present["imu"], path, on_bad_sample)
               if "imu" in present else None)
        frames = None
        if "left" in present and "right" in present:
            lt, lrec, cam_frame, size = rb.read_image_index(reader, present["left"], path,
                                                            on_bad_sample)
            rt, rrec, _, _ = rb.read_image_index(reader, present["right"], path,
                                                 on_bad_sample)
            il, ir = associate(lt * 1e-9, rt * 1e-9, _tol_s(lt * 1e-9))
            clock_ns = lt[il]
            keys_l = {Path(f"{path}/{present['left'].lstrip('/')}/{lt[i]}"):
                      (present["left"], int(lrec[i])) for i in il}
            keys_r = {Path(f"{path}/{present['right'].lstrip('/')}/{rt[i]}"):
                      (present["right"], int(rrec[i])) for i in ir}
            left_keys, right_keys = list(keys_l), list(keys_r)
        elif imu is not None:
            clock_ns, cam_frame, size = imu[0], "", (0, 0)
        elif "gnss" in present:
            fixes = rb.read_navsatfix(reader, present["gnss"], path, on_bad_sample)
            clock_ns, cam_frame, size = fixes.t_ns, "", (0, 0)
        else:
            raise MissingDataError(f"{path}: none of the configured image, IMU or GNSS topics "
                                   "is in the bag; it has: "
                                   + ", ".join(sorted(rb.bag_topics(reader))))
        t_all = (clock_ns - clock_ns[0]).astype(float) * 1e-9
        tol = _tol_s(t_all)
        keep = np.arange(len(clock_ns))
        if imu is not None:  # every frame needs its IMU sample (one record per frame)
            keep, i_imu = associate(t_all, (imu[0] - clock_ns[0]) * 1e-9, tol)
        idx = _select(len(keep), first, last, step, f"{path} ({len(keep)} frames)")
        sel = keep[idx]
        t0_ns = int(clock_ns[sel[0]])
        t_s = (clock_ns[sel] - t0_ns).astype(float) * 1e-9
        imu_frame = ""
        samples = None
        if imu is not None:
            j = i_imu[idx]
            samples = ImuSamples(t_s, imu[1][j], imu[2][j])
            imu_frame = _first_frame_id(reader, present["imu"], path)
        calib = rect = None
        if "left" in present and "right" in present:
            calib, rect = _calibration(reader, present, path, imu_frame, cam_frame, size,
                                       kalibr)
            frames = StereoFrames(tuple(left_keys[i] for i in sel),
                                  tuple(right_keys[i] for i in sel),
                                  rb.BagImageReader(path, {**keys_l, **keys_r}, rect,
                                                    {present["left"]: 0, present["right"]: 1}))
        if frames is not None and calib is None:
            raise MissingDataError(f"{path}: the bag has images but no CameraInfo on "
                                   f"{topics.get('left_info')}/{topics.get('right_info')}; "
                                   "give dataset.kalibr.camchain=PATH")
        pose_truth = ("truth" in present and rb.bag_topics(reader)[present["truth"]]
                      != "sensor_msgs/msg/NavSatFix")
        gps, gps_filled = _fixes(reader, present, path, t_s, t0_ns, tol, pose_truth,
                                 on_bad_sample)
        if gps is not None and gps_filled.any() and len(gps) != len(t_s):
            gps = gps.slice(~gps_filled)  # no truth attitude on every frame: drop NO_FIX
        speed = None
        if "speed" in present:
            ts_ns, v = rb.read_speed(reader, present["speed"], path, on_bad_sample)
            i, k = associate(t_s, (ts_ns - t0_ns) * 1e-9, tol)
            speed = SpeedSamples(t_s[i], v[k]) if len(i) else None
        gt = extra = None
        if "truth" in present:
            tr = rb.read_truth(reader, present["truth"], path, on_bad_sample)
            gt = _truth(tr, t_s, t0_ns, calib, frames is not None, present["truth"], path,
                        None if gps is None else gps.lla_deg_deg_m[0])
            if gps is not None and len(gps) == len(t_s) and tr.kind == "pose":
                extra = _extra(tr, t_s, t0_ns, gps_filled, tol)
                log.warning("%s: the IMU and GPS tracks are scored against the GNSS "
                            "positions with the attitude of %s, as on KITTI, whose fixes "
                            "are the truth; for a receiver's fixes give a NavSatFix truth "
                            "topic (dataset.topics.truth)", path, present["truth"])
    fp = {"loader": "rosbag", "bag": rb.bag_fingerprint(path), "topics": present,
          "frames": sel.tolist(), "kalibr": {k: _file_hash(v) for k, v in kalibr.items() if v}}
    return Sequence(name=f"rosbag/{path.stem}", t_s=t_s, frames=frames, calib=calib,
                    imu=samples, gps=gps, ground_truth=gt, oxts=extra, speed=speed,
                    t0_unix_s=t0_ns * 1e-9,  # ROS header stamps are Unix time
                    truth_has_orientation=gt is None or tr.kind == "pose",
                    fingerprint=_hash(fp), source=f"{path} frames {idx[0]}..{idx[-1]} "
                    f"step {step} topics " + ", ".join(f"{k}={v}" for k, v in present.items()))


def _first_frame_id(reader: Any, topic: str, where: Path) -> str:
    for _, _, m in rb._messages(reader, topic, ("sensor_msgs/msg/Imu",), where):
        return str(m.header.frame_id).lstrip("/")
    return ""


def _fixes(reader: Any, present: dict[str, str], where: Path, t_s: np.ndarray, t0_ns: int,
           tol: float, filled_ok: bool, on_bad: str = "error"
           ) -> tuple[GpsFixes | None, np.ndarray]:
    """The GNSS fixes on the frame clock (fixes without a frame are left out), and an (M,)
    bool mask of NO_FIX records kept as "filled" ones.

    NO_FIX records are dropped, except where ``filled_ok`` (the bag has pose truth): then a
    NO_FIX record with a position within 1 km of the first real fix is kept and flagged,
    as KITTI's reader keeps the records its logger filled in (the GPS step drops them after
    the error model, the IMU holds its samples there, the metrics leave their truth out).
    """
    if "gnss" not in present:
        return None, np.zeros(0, bool)
    fx = rb.read_navsatfix(reader, present["gnss"], where, on_bad)
    t_ns, lla, cov = fx.t_ns, fx.lla_deg_deg_m, fx.cov_enu_m2
    filled = np.zeros(len(t_ns), bool)
    if filled_ok and len(fx.no_fix_t_ns) and len(t_ns) and cov is None:
        near = np.linalg.norm(lla_to_level_m(fx.no_fix_lla, lla[0])[:, :2], axis=1) < 1000.0
        t_ns = np.concatenate([t_ns, fx.no_fix_t_ns[near]])
        lla = np.vstack([lla, fx.no_fix_lla[near]])
        filled = np.concatenate([filled, np.ones(int(near.sum()), bool)])
        order = np.argsort(t_ns, kind="stable")
        t_ns, lla, filled = t_ns[order], lla[order], filled[order]
    i, k = associate(t_s, (t_ns - t0_ns) * 1e-9, tol)
    if len(i) == 0:
        return None, np.zeros(0, bool)
    lla = lla[k]
    cov = None if cov is None else cov[k]
    return GpsFixes(t_s[i], lla, lla_to_level_m(lla, lla[0]), cov), filled[k]


def _extra(tr: rb.Truth, t_s: np.ndarray, t0_ns: int, filled: np.ndarray,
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


def _file_hash(path: Any) -> str:
    import hashlib

    p = Path(str(path))
    if not p.is_file():
        raise DataFormatError("no such file", p)
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _hash(doc: dict[str, Any]) -> str:
    import hashlib
    import json

    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def rosbag_contents(path: Path, topics: Mapping[str, Any]) -> Any:
    """:class:`~odofuse.data.loaders.DatasetContents` of a bag from its topic list (no
    message is read); ``missing`` names each absent topic and lists the bag's topics."""
    from odofuse.data.loaders import DatasetContents

    if not Path(path).exists():
        from odofuse.io.listing import nearest_listing

        near = nearest_listing(Path(path))
        raise ConfigError(f"dataset.path: {path} does not exist" + (f" ({near})" if near else ""))
    present, avail = bag_contents(path, topics)
    listing = ", ".join(f"{t} ({typ})" for t, typ in sorted(avail.items())) or "none"

    def why(*keys: str) -> str:
        gone = [k for k in keys if k not in present]
        return "; ".join(f"dataset.topics.{k}={topics.get(k)} is not in the bag" for k in gone) \
            + f" (the bag's topics: {listing})"

    missing = {}
    images = "left" in present and "right" in present
    if not images:
        missing["images"] = why("left", "right")
    imu_gps = "imu" in present and "gnss" in present
    if not imu_gps:
        missing["imu_gps"] = why("imu", "gnss")
    if "truth" not in present:
        missing["ground_truth"] = why("truth")
    if "speed" not in present:
        missing["speed"] = why("speed")
    return DatasetContents(images, imu_gps, "truth" in present, missing,
                           speed="speed" in present)
