"""The ROS bag loader: a bag's streams on one frame clock -> :class:`Sequence` (see
:mod:`odofuse.data.rosbag`)."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.geodesy import lla_to_level_m
from odofuse.core.timing import associate
from odofuse.core.types import GpsFixes, ImuSamples, SpeedSamples
from odofuse.data.rosbag.calibration import bag_calibration
from odofuse.data.rosbag.topics import present_topics
from odofuse.data.rosbag.truth import truth_extra, truth_on_frames
from odofuse.data.sequence import Sequence, StereoFrames
from odofuse.errors import DataFormatError, MissingDataError
from odofuse.io import rosbag_read as rb

log = logging.getLogger("odofuse")

__all__ = ["load_rosbag"]


def _tol_s(t_s: np.ndarray) -> float:
    """Half the median interval of the clock ``t_s`` (0.05 s with fewer than two stamps):
    the median, so that a jittery clock (a phone IMU's) does not shrink it."""
    d = np.diff(t_s)
    return 0.5 * float(np.median(d)) if len(d) and np.median(d) > 0 else 0.05


def load_rosbag(path: Path, topics: Mapping[str, Any], kalibr: Mapping[str, Any] | None = None,
                first: int = 0, last: int | None = None, step: int = 1,
                on_bad_sample: str = "error") -> Sequence:
    """The :class:`Sequence` of a ROS bag (:mod:`odofuse.data.rosbag`: the frame clock).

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
    from odofuse.data.loaders.common import select_frames
    from odofuse.data.loaders.frame_imu import centred_means, interval_means

    path = Path(path)
    kalibr = {k: kalibr.get(k) for k in ("camchain", "imu")} if kalibr else {}
    if kalibr.get("imu"):
        from odofuse.io.kalibr import read_kalibr_imu

        read_kalibr_imu(Path(str(kalibr["imu"])))  # validated; its noise figures are not used
    with rb.open_bag(path) as reader:
        present = present_topics(topics, rb.bag_topics(reader))
        imu = (rb.read_imu(reader, present["imu"], path, on_bad_sample)
               if "imu" in present else None)
        frames = fixes = None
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
        idx = select_frames(len(keep), first, last, step, f"{path} ({len(keep)} frames)")
        sel = keep[idx]
        t0_ns = int(clock_ns[sel[0]])
        t_s = (clock_ns[sel] - t0_ns).astype(float) * 1e-9
        imu_frame = ""
        samples = None
        if imu is not None:
            # as KITTI's reader: each frame's rate is the mean of the messages since the
            # previous frame's, its acceleration the mean of those around it (frame_records)
            j = i_imu[idx]
            samples = ImuSamples(t_s, centred_means(imu[1], j), interval_means(imu[2], j),
                                 max(1, int(np.rint(np.median(np.diff(j))))) if len(j) > 1
                                 else 1)
            imu_frame = _first_frame_id(reader, present["imu"], path)
        calib = rect = None
        if "left" in present and "right" in present:
            calib, rect = bag_calibration(reader, present, path, imu_frame, cam_frame, size,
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
                                 on_bad_sample, read=fixes)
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
            gt = truth_on_frames(tr, t_s, t0_ns, calib, frames is not None, present["truth"],
                                 path, None if gps is None else gps.lla_deg_deg_m[0])
            if gps is not None and len(gps) == len(t_s) and tr.kind == "pose":
                extra = truth_extra(tr, t_s, t0_ns, gps_filled, tol)
                log.warning("%s: the IMU and GPS tracks are scored against the GNSS "
                            "positions with the attitude of %s, as on KITTI, whose fixes "
                            "are the truth; for a receiver's fixes give a NavSatFix truth "
                            "topic (dataset.topics.truth)", path, present["truth"])
    fp = {"loader": "rosbag", "bag": rb.bag_fingerprint(path), "topics": present,
          "frames": sel.tolist(), "kalibr": {k: _file_hash(v) for k, v in kalibr.items() if v}}
    return Sequence(name=f"rosbag/{path.stem}", t_s=t_s, frames=frames, calib=calib,
                    imu=samples, gps=gps, ground_truth=gt, oxts=extra, speed=speed,
                    t0_unix_s=t0_ns * 1e-9,  # ROS header stamps are Unix time
                    imu_rates="interval_mean" if samples is not None else None,
                    truth_has_orientation=gt is None or tr.kind == "pose",
                    fingerprint=_hash(fp), source=f"{path} frames {idx[0]}..{idx[-1]} "
                    f"step {step} topics " + ", ".join(f"{k}={v}" for k, v in present.items()))


def _first_frame_id(reader: Any, topic: str, where: Path) -> str:
    for _, _, m in rb.messages(reader, topic, ("sensor_msgs/msg/Imu",), where):
        return str(m.header.frame_id).lstrip("/")
    return ""


def _fixes(reader: Any, present: dict[str, str], where: Path, t_s: np.ndarray, t0_ns: int,
           tol: float, filled_ok: bool, on_bad: str = "error", read: Any = None
           ) -> tuple[GpsFixes | None, np.ndarray]:
    """The GNSS fixes on the frame clock (fixes without a frame are left out), and an (M,)
    bool mask of NO_FIX records kept as "filled" ones.

    NO_FIX records are dropped, except where ``filled_ok`` (the bag has pose truth): then a
    NO_FIX record with a position within 1 km of the first real fix is kept and flagged,
    as KITTI's reader keeps the records its logger filled in (the GPS step drops them after
    the error model, the IMU holds its samples there, the metrics leave their truth out).
    ``read``: the topic's records where the caller has read them already (a GNSS-only bag,
    whose clock they are).
    """
    if "gnss" not in present:
        return None, np.zeros(0, bool)
    fx = read if read is not None else rb.read_navsatfix(reader, present["gnss"], where, on_bad)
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
