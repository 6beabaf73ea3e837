"""KITTI odometry reader: ``root/dataset/sequences/<NN>`` -> :class:`Sequence`, with the IMU
and GPS of the raw drive behind the sequence when the raw root is given."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from odofuse.core.types import Trajectory
from odofuse.data.loaders.common import (
    KITTI_IMU_GRADE,
    KITTI_IMU_RATES,
    Fingerprint,
    oxts_sensors,
    rebase,
    select_frames,
    stereo_frames,
    stereo_paths,
)
from odofuse.data.loaders.contents import ODOMETRY_TO_RAW, odometry_base
from odofuse.data.loaders.frame_imu import frame_records
from odofuse.data.sequence import Sequence
from odofuse.errors import DataFormatError, MissingDataError
from odofuse.io import kitti
from odofuse.io.listing import found_in
from odofuse.vision.image_io import png_size_px

__all__ = ["load_kitti_odometry"]


def load_kitti_odometry(root: Path, sequence: str, first: int = 0, last: int | None = None,
                        step: int = 1, raw_root: Path | None = None) -> Sequence:
    """Load a KITTI odometry sequence ``root/dataset/sequences/<sequence>``.

    The frame range is what the images cover: ``image_0``/``image_1`` may hold fewer frames
    than ``times.txt`` (an excerpt); frames beyond the images are a MissingDataError.

    Parameters
    ----------
    root : folder holding ``dataset/sequences/NN`` and ``dataset/poses/NN.txt``.
    sequence : two-digit name, e.g. ``"06"``.
    first, last, step : frame selection, ``last`` inclusive (default: the last image).
    raw_root : KITTI raw root (``<date>/<date>_drive_<drive>_sync/oxts``, ``<date>/calib_*``).
        With it the sequence gets IMU, GPS (RTK-grade OXTS position, ENU about the first
        selected fix), OXTS extras and ``calib.T_cam0_imu``; OXTS record = raw start frame of
        :data:`ODOMETRY_TO_RAW` + odometry frame index; with ``step`` > 1 a frame's IMU
        sample averages the records between the frames
        (:func:`~odofuse.data.loaders.frame_imu.frame_records`).

    Returns
    -------
    Sequence with ``t_s`` from ``times.txt`` re-based to 0 at the first selected frame (IMU
    and GPS share it) and ground truth ``T_cam0first_cam0`` (world ``"cam0_first"``, body
    ``"cam0"``) re-based on the first selected frame, when ``poses/NN.txt`` exists.
    """
    base = odometry_base(root)
    seq_dir = base / "sequences" / sequence
    if not seq_dir.is_dir():
        raise DataFormatError("missing folder; " + found_in(seq_dir.parent, keep=Path.is_dir),
                              seq_dir)
    fp = Fingerprint()
    left, right = stereo_paths(seq_dir / "image_0", seq_dir / "image_1", 6)
    times = kitti.read_times(seq_dir / "times.txt")
    if len(times) < len(left):
        raise DataFormatError(f"{len(times)} timestamps but {len(left)} images in "
                              f"{seq_dir / 'image_0'}", seq_dir / "times.txt")
    idx = select_frames(len(left), first, last, step, f"{seq_dir / 'image_0'}")
    P = kitti.read_odometry_calib(seq_dir / "calib.txt")
    fp.files([seq_dir / "calib.txt", seq_dir / "times.txt"])
    fp.files([left[i] for i in idx] + [right[i] for i in idx])
    t_s = times[idx] - times[idx[0]]
    gt = None
    poses_path = base / "poses" / f"{sequence}.txt"
    if poses_path.is_file():
        T = kitti.read_poses(poses_path)
        if len(T) < len(left):
            raise DataFormatError(f"{len(T)} poses but {len(left)} images", poses_path)
        gt = Trajectory(t_s, rebase(T[idx]), "cam0_first", "cam0")
        fp.file(poses_path)
    T_cam0_imu = imu = gps = extra = None
    if raw_root is not None:
        T_cam0_imu, rec = _raw_for_odometry(Path(raw_root), sequence, idx, fp)
        imu, gps, extra = oxts_sensors(rec, t_s, step)
    calib = kitti.stereo_calib_from_projections(P["P0"], P["P1"], png_size_px(left[0]),
                                                T_cam0_imu)
    fp.data({"loader": "kitti_odometry", "sequence": sequence, "frames": idx.tolist(),
             "raw": raw_root is not None})
    return Sequence(name=f"kitti_odometry/{sequence}", t_s=t_s,
                    frames=stereo_frames(left, right, idx), calib=calib, imu=imu, gps=gps,
                    ground_truth=gt, oxts=extra, fingerprint=fp.hexdigest(),
                    source=f"{seq_dir} frames {idx[0]}..{idx[-1]} step {step}"
                    + (f" + raw {raw_root}" if raw_root is not None else ""),
                    imu_grade=KITTI_IMU_GRADE if imu is not None else None,
                    imu_rates=KITTI_IMU_RATES if imu is not None else None)


def _raw_for_odometry(raw_root: Path, sequence: str, idx: np.ndarray,
                      fp: Fingerprint) -> tuple[np.ndarray | None, np.ndarray]:
    """``(T_cam0_imu, OXTS records (len(idx), 30))`` of the raw drive behind ``sequence``."""
    if sequence not in ODOMETRY_TO_RAW:
        raise MissingDataError(f"odometry sequence {sequence} has no KITTI raw drive, so no "
                               "IMU/GPS (known: " + ", ".join(ODOMETRY_TO_RAW) + ")")
    r = ODOMETRY_TO_RAW[sequence]
    date_dir = raw_root / r.date
    oxts_dir = date_dir / f"{r.date}_drive_{r.drive}_sync" / "oxts"
    rec = kitti.read_oxts(oxts_dir)
    need = r.start + int(idx[-1])
    if need >= len(rec) or need > r.end:
        raise MissingDataError(f"odometry frame {idx[-1]} needs OXTS record {need}, but "
                               f"{oxts_dir} has {len(rec)} (range {r.start}..{r.end})")
    calib = kitti.read_raw_calib(date_dir)
    fp.files(sorted(date_dir.glob("calib_*.txt")))
    # every record up to the last frame: with step > 1 those between the frames give the
    # frames' IMU samples (frame_records)
    fp.files([oxts_dir / "data" / f"{r.start + i:010d}.txt"
              for i in range(int(idx[0]), int(idx[-1]) + 1)])
    return calib.T_cam0_imu, frame_records(rec, r.start + idx)

