"""KITTI raw reader: a synced drive ``root/<date>/<date>_drive_<drive>_sync`` ->
:class:`Sequence` (OXTS always; stereo images, calibration and vehicle speed where present)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from odofuse.core.geodesy import oxts_to_T_level_imu
from odofuse.core.geometry import interpolate_poses, inv_T
from odofuse.core.types import SpeedSamples, StereoCalib, Trajectory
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
from odofuse.data.loaders.frame_imu import frame_records
from odofuse.data.sequence import Sequence
from odofuse.errors import DataFormatError
from odofuse.io import kitti
from odofuse.io.listing import holds
from odofuse.io.speed_files import SPEED_FILE, read_speed

__all__ = ["load_kitti_raw"]


def load_kitti_raw(root: Path, date: str, drive: str, first: int = 0, last: int | None = None,
                   step: int = 1) -> Sequence:
    """Load a KITTI raw synced drive ``root/<date>/<date>_drive_<drive>_sync``.

    OXTS (``oxts/data``, ``oxts/timestamps.txt``) is required. With ``image_00``/``image_01``
    the drive needs the date's calibration and the image count must equal the OXTS count;
    ``t_s`` then comes from ``image_00/timestamps.txt`` and the ground truth is
    ``T_cam0first_cam0 = T_cam0_imu @ T_imu0_imuk @ inv(T_cam0_imu)``, with the OXTS poses
    interpolated to the camera's timestamps (:func:`_truth_at_camera_times`). Without images,
    ``frames`` is None, ``t_s`` comes from the OXTS timestamps, ``calib`` is read when the
    calibration files exist (else None, or without ``T_cam0_imu``), and the ground truth is
    ``T_level_imu`` (world ``"level"``, body ``"imu"``) of :func:`oxts_to_T_level_imu` over
    the selected records. IMU and GPS share ``t_s`` (one record per frame, 10 Hz); with
    ``step`` > 1 a frame's IMU sample averages the records between the frames
    (:func:`~odofuse.data.loaders.frame_imu.frame_records`), its GPS fix is its own record's. A
    ``speed/speed.txt`` (vehicle speed, :mod:`odofuse.io.speed_files`: the synthetic drive
    writes one) is read into ``speed``.
    """
    root = Path(root)
    date_dir = root / date
    drive_dir = date_dir / f"{date}_drive_{drive}_sync"
    if not drive_dir.is_dir():
        raise DataFormatError(f"missing folder; {date_dir} {holds(date_dir)}", drive_dir)
    fp = Fingerprint()
    oxts_dir = drive_dir / "oxts"
    rec = kitti.read_oxts(oxts_dir)
    t_ns = kitti.read_raw_timestamps_ns(oxts_dir / "timestamps.txt")
    if len(t_ns) != len(rec):
        raise DataFormatError(f"{len(t_ns)} timestamps but {len(rec)} records in "
                              f"{oxts_dir / 'data'}", oxts_dir / "timestamps.txt")
    left, right, cam_t_ns = _raw_images(drive_dir, len(rec))
    oxts_t_ns = t_ns
    calib: StereoCalib | None
    if left:
        t_ns = cam_t_ns
        calib = kitti.read_raw_calib(date_dir)
        fp.files([drive_dir / "image_00" / "timestamps.txt"])
    else:
        calib = _optional_raw_calib(date_dir)
    idx = select_frames(len(rec), first, last, step, f"{oxts_dir / 'data'}")
    frames = stereo_frames(left, right, idx) if left else None
    if frames is not None:
        fp.files(list(frames.left_paths) + list(frames.right_paths))
    fp.files(sorted(date_dir.glob("calib_*.txt")) + [oxts_dir / "timestamps.txt"])
    # every record up to the last frame: with step > 1 those between the frames give the
    # frames' IMU samples (frame_records)
    fp.files([oxts_dir / "data" / f"{i:010d}.txt" for i in range(idx[0], idx[-1] + 1)])
    fp.data({"loader": "kitti_raw", "date": date, "drive": drive, "frames": idx.tolist()})
    t_s = (t_ns[idx] - t_ns[idx[0]]).astype(float) * 1e-9
    if frames is not None:
        # read_raw_calib (a drive with images) always gives T_cam0_imu
        assert calib is not None and calib.T_cam0_imu is not None
        T_c_i = calib.T_cam0_imu
        T_level_imu = _truth_at_camera_times(rec, oxts_t_ns, t_ns[idx])
        rec = frame_records(rec, idx)
        gt = Trajectory(t_s, T_c_i @ rebase(T_level_imu) @ inv_T(T_c_i), "cam0_first", "cam0")
    else:
        rec = frame_records(rec, idx)
        T_level_imu = oxts_to_T_level_imu(rec[:, 0:3], rec[:, 3:6])
        gt = Trajectory(t_s, T_level_imu, "level", "imu")
    imu, gps, extra = oxts_sensors(rec, t_s, step)
    speed = _wheel_speed(drive_dir, t_ns, idx)
    if speed is not None:
        fp.file(drive_dir / SPEED_FILE)
    return Sequence(name=f"kitti_raw/{date}_drive_{drive}", t_s=t_s, frames=frames, calib=calib,
                    imu=imu, gps=gps, ground_truth=gt, oxts=extra, fingerprint=fp.hexdigest(),
                    source=f"{drive_dir} frames {idx[0]}..{idx[-1]} step {step}", speed=speed,
                    t0_unix_s=float(t_ns[idx[0]]) * 1e-9, imu_grade=KITTI_IMU_GRADE,
                    imu_rates=KITTI_IMU_RATES)


def _truth_at_camera_times(rec: np.ndarray, oxts_t_ns: np.ndarray,
                           cam_t_ns: np.ndarray) -> np.ndarray:
    """(M, 4, 4) ``T_level_imu`` of the OXTS records ``rec`` (all of the drive, at their
    strictly increasing timestamps ``oxts_t_ns``) at the camera's timestamps ``cam_t_ns``.

    KITTI's synced OXTS gives one 100 Hz record per frame, the nearest one: it is up to
    5 ms off the camera's timestamp (2011_09_26_drive_0039: 0.0 +- 2.8 ms). At 10 m/s that
    is 5 cm, more than VO's own per-frame error, so the truth of an image is the OXTS
    poses interpolated to its time (:func:`odofuse.core.geometry.interpolate_poses`).
    """
    T_level_imu = oxts_to_T_level_imu(rec[:, 0:3], rec[:, 3:6])
    if len(rec) < 2:
        return T_level_imu
    t = (oxts_t_ns - oxts_t_ns[0]).astype(float) * 1e-9
    tq = (cam_t_ns - oxts_t_ns[0]).astype(float) * 1e-9
    return interpolate_poses(t, T_level_imu, tq)


def _raw_images(drive_dir: Path, n_oxts: int) -> tuple[list[Path], list[Path], np.ndarray]:
    """Left/right image files and camera timestamps (ns) of a raw drive; empty lists when
    the drive has no image folders. The image count must equal the OXTS count."""
    left_dir, right_dir = drive_dir / "image_00", drive_dir / "image_01"
    if not (left_dir.exists() or right_dir.exists()):
        return [], [], np.zeros(0, np.int64)
    left, right = stereo_paths(left_dir / "data", right_dir / "data", 10)
    if len(left) != n_oxts:
        raise DataFormatError(f"frame-count mismatch: {len(left)} images in "
                              f"{left_dir / 'data'} but {n_oxts} OXTS records in "
                              f"{drive_dir / 'oxts' / 'data'}", drive_dir)
    t_ns = kitti.read_raw_timestamps_ns(left_dir / "timestamps.txt")
    if len(t_ns) != len(left):
        raise DataFormatError(f"{len(t_ns)} timestamps but {len(left)} images",
                              left_dir / "timestamps.txt")
    return left, right, t_ns


def _optional_raw_calib(date_dir: Path) -> StereoCalib | None:
    """Calibration of an image-less drive: full, without ``T_cam0_imu``, or None."""
    if not (date_dir / "calib_cam_to_cam.txt").is_file():
        return None
    if all((date_dir / f).is_file() for f in ("calib_velo_to_cam.txt", "calib_imu_to_velo.txt")):
        return kitti.read_raw_calib(date_dir)
    cam = kitti.read_cam_to_cam(date_dir / "calib_cam_to_cam.txt")
    return kitti.stereo_calib_from_projections(cam.P_rect_00, cam.P_rect_01, cam.image_size_px)



def _wheel_speed(drive_dir: Path, frame_ns: np.ndarray, idx: np.ndarray) -> SpeedSamples | None:
    """The drive's speed records (``speed/speed.txt``, :mod:`odofuse.io.speed_files`; the
    synthetic drive writes them, KITTI has none) over the selected frames' time span, on the
    clock of ``t_s`` (origin: frame ``idx[0]``'s timestamp in ``frame_ns``), or None."""
    path = drive_dir / SPEED_FILE
    if not path.is_file():
        return None
    t_ns, v = read_speed(path)
    t0, t1 = frame_ns[int(idx[0])], frame_ns[int(idx[-1])]
    half = int(np.median(np.diff(frame_ns))) // 2 if len(frame_ns) > 1 else 0
    keep = (t_ns >= t0 - half) & (t_ns <= t1 + half)
    if not keep.any():
        raise DataFormatError(f"no speed record within the selected frames' times "
                              f"({t0}..{t1} ns)", path)
    return SpeedSamples((t_ns[keep] - t0).astype(float) * 1e-9, v[keep])


