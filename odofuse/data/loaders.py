"""Dataset loaders: KITTI odometry, KITTI raw and the synthetic drive -> :class:`Sequence`.

All three end in the same readers (``odofuse.io.kitti``); images are read lazily through
``odofuse.vision.image_io.read_gray``. Every ``Sequence`` carries a ``fingerprint``: sha256
over the content of every file read (calibration, times, poses, OXTS, images) and the frame
selection, so that a pipeline cache keyed on it changes when the data change.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.geodesy import lla_to_level_m, oxts_to_T_level_imu
from odofuse.core.geometry import interpolate_poses, inv_T
from odofuse.core.types import GpsFixes, ImuSamples, SpeedSamples, StereoCalib, Trajectory
from odofuse.data.sequence import OxtsExtra, Sequence, StereoFrames
from odofuse.data.synthetic import (
    CAMERA_POSES_FILE,
    GENERATOR_VERSION,
    SyntheticParams,
    generate_drive,
)
from odofuse.errors import ConfigError, DataFormatError, MissingDataError
from odofuse.io import kitti
from odofuse.io.listing import found_in, holds
from odofuse.io.locks import hold_shared
from odofuse.io.speed_files import SPEED_FILE, read_speed
from odofuse.vision.image_io import png_size_px, read_gray

__all__ = [
    "ODOMETRY_TO_RAW",
    "DatasetContents",
    "check_selection",
    "list_odometry_sequences",
    "list_raw_drives",
    "odometry_contents",
    "raw_contents",
    "RawDriveRange",
    "load_kitti_odometry",
    "load_kitti_raw",
    "load_synthetic",
    "synthetic_key",
]

log = logging.getLogger("odofuse")


@dataclasses.dataclass(frozen=True)
class RawDriveRange:
    """The raw drive an odometry sequence was cut from: frames ``start..end`` (inclusive)."""

    date: str
    drive: str
    start: int
    end: int


ODOMETRY_TO_RAW: dict[str, RawDriveRange] = {
    "00": RawDriveRange("2011_10_03", "0027", 0, 4540),
    "01": RawDriveRange("2011_10_03", "0042", 0, 1100),
    "02": RawDriveRange("2011_10_03", "0034", 0, 4660),
    "04": RawDriveRange("2011_09_30", "0016", 0, 270),
    "05": RawDriveRange("2011_09_30", "0018", 0, 2760),
    "06": RawDriveRange("2011_09_30", "0020", 0, 1100),
    "07": RawDriveRange("2011_09_30", "0027", 0, 1100),
    "08": RawDriveRange("2011_09_30", "0028", 1100, 5170),
    "09": RawDriveRange("2011_09_30", "0033", 0, 1590),
    "10": RawDriveRange("2011_09_30", "0034", 0, 1200),
}
"""KITTI odometry devkit mapping (``readme.txt``); sequence 03 has no raw drive."""


@dataclasses.dataclass(frozen=True)
class DatasetContents:
    """What a drive on disk provides, from its folder layout alone (nothing is read).

    ``missing`` says, per absent kind (``"images"``, ``"imu_gps"``, ``"ground_truth"``,
    ``"speed"``), why it is absent, naming the folder or file looked for. ``speed``: a
    vehicle-speed sensor (the synthetic drive's wheel speed; KITTI has none). ``imu``: IMU
    samples, for a dataset that records them without GPS (EuRoC); None where IMU and GPS
    come together (``imu_gps``).
    """

    images: bool
    imu_gps: bool
    ground_truth: bool
    missing: dict[str, str] = dataclasses.field(default_factory=dict)
    speed: bool = False
    imu: bool | None = None


def odometry_base(root: Path) -> Path:
    """The folder holding ``sequences/`` and ``poses/``: ``root/dataset`` (the layout of the
    KITTI download) or ``root`` itself when it already is that folder."""
    root = Path(root)
    if not (root / "dataset" / "sequences").is_dir() and (root / "sequences").is_dir():
        return root
    return root / "dataset"


def odometry_contents(root: Path, sequence: str, raw_root: Path | None) -> DatasetContents:
    """:class:`DatasetContents` of KITTI odometry sequence ``sequence`` under ``root``."""
    base = odometry_base(root)
    seq_dir = base / "sequences" / sequence
    missing: dict[str, str] = {}
    images = (seq_dir / "image_0").is_dir() and (seq_dir / "image_1").is_dir()
    if not images:
        missing["images"] = (f"no {seq_dir / 'image_0'} and {seq_dir / 'image_1'} "
                             f"({seq_dir} {holds(seq_dir)})")
    poses = base / "poses" / f"{sequence}.txt"
    if not poses.is_file():
        missing["ground_truth"] = f"no {poses}"
    imu_gps = False
    if raw_root is None:
        missing["imu_gps"] = ("dataset.raw_root is not set (the KITTI raw root holding "
                              "<date>/<date>_drive_<drive>_sync/oxts)")
    elif sequence not in ODOMETRY_TO_RAW:
        missing["imu_gps"] = f"odometry sequence {sequence} has no KITTI raw drive"
    else:
        r = ODOMETRY_TO_RAW[sequence]
        oxts = Path(raw_root) / r.date / f"{r.date}_drive_{r.drive}_sync" / "oxts"
        imu_gps = oxts.is_dir()
        if not imu_gps:
            missing["imu_gps"] = f"no {oxts} (sequence {sequence} is raw drive {r.drive})"
    return DatasetContents(images, imu_gps, poses.is_file(), missing)


def raw_contents(root: Path, date: str, drive: str) -> DatasetContents:
    """:class:`DatasetContents` of KITTI raw drive ``<date>_drive_<drive>_sync``."""
    drive_dir = Path(root) / date / f"{date}_drive_{drive}_sync"
    missing: dict[str, str] = {}
    images = (drive_dir / "image_00").is_dir() and (drive_dir / "image_01").is_dir()
    if not images:
        missing["images"] = f"no {drive_dir / 'image_00'} and {drive_dir / 'image_01'} " \
                            f"(an OXTS-only drive: {drive_dir} {holds(drive_dir)})"
    oxts = (drive_dir / "oxts").is_dir()
    if not oxts:
        missing["imu_gps"] = missing["ground_truth"] = \
            f"no {drive_dir / 'oxts'} ({drive_dir} {holds(drive_dir)})"
    speed = (drive_dir / SPEED_FILE).is_file()
    if not speed:
        missing["speed"] = f"no {drive_dir / SPEED_FILE} (KITTI records no vehicle speed)"
    return DatasetContents(images, oxts, oxts, missing, speed=speed)


def list_raw_drives(root: Path) -> list[str]:
    """Every KITTI raw synced drive under ``root`` with OXTS, as ``DATE/DRIVE`` (sorted).

    Looks for ``root/<date>/<date>_drive_<drive>_sync/oxts`` (the usual raw download).
    """
    out = []
    for oxts in sorted(Path(root).glob("*/*_drive_*_sync/oxts")):
        drive_dir = oxts.parent
        date = drive_dir.parent.name
        prefix = f"{date}_drive_"
        if oxts.is_dir() and drive_dir.name.startswith(prefix):
            out.append(f"{date}/{drive_dir.name[len(prefix):-len('_sync')]}")
    return out


def list_odometry_sequences(root: Path) -> list[str]:
    """Every KITTI odometry sequence under ``root`` with stereo images (sorted names)."""
    base = odometry_base(root)
    return sorted(d.name for d in (base / "sequences").glob("*")
                  if (d / "image_0").is_dir() and (d / "image_1").is_dir())


# ----------------------------------------------------------------------------- helpers
class _Fingerprint:
    """sha256 over (name, content) of files and JSON-able selection data."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def file(self, path: Path) -> None:
        self._h.update(Path(path).name.encode() + b"\0")
        self._h.update(hashlib.sha256(Path(path).read_bytes()).digest())

    def files(self, paths: list[Path]) -> None:
        for p in paths:
            self.file(p)

    def data(self, obj: object) -> None:
        self._h.update(json.dumps(obj, sort_keys=True).encode() + b"\0")

    def hexdigest(self) -> str:
        return self._h.hexdigest()


def check_selection(first: int, last: int | None, step: int) -> None:
    """ConfigError unless ``first >= 0``, ``step >= 1`` and ``last`` is None or ``>= first``."""
    if step < 1 or first < 0 or (last is not None and last < first):
        raise ConfigError(f"dataset.first/last/step: bad frame selection first={first} "
                          f"last={last} step={step} (need first >= 0, step >= 1, "
                          "last >= first or null)")


def _select(n: int, first: int, last: int | None, step: int, where: str) -> np.ndarray:
    """Frame indices ``first..last`` (inclusive) by ``step`` within ``0..n-1``."""
    check_selection(first, last, step)
    last = n - 1 if last is None else last
    if first >= n or last >= n:
        raise MissingDataError(f"frames {first}..{last} requested but {where} has only "
                               f"frames 0..{n - 1}")
    return np.arange(first, last + 1, step)


def _rebase(T: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses expressed in the frame of the first: ``inv(T[0]) @ T``."""
    return inv_T(T[0]) @ T


def _check_numbered(paths: list[Path], width: int, folder: Path) -> None:
    for k, p in enumerate(paths):
        if p.stem != f"{k:0{width}d}":
            raise DataFormatError(f"images not numbered 0..N-1: expected {k:0{width}d}.png at "
                                  f"position {k}, found {p.name}", folder)


def _stereo_paths(left_dir: Path, right_dir: Path, width: int) -> tuple[list[Path], list[Path]]:
    left, right = kitti.list_files(left_dir, ".png"), kitti.list_files(right_dir, ".png")
    if len(left) != len(right):
        raise DataFormatError(f"{len(left)} images in {left_dir} but {len(right)} in "
                              f"{right_dir}", left_dir.parent)
    if not left:
        raise DataFormatError("no images", left_dir)
    _check_numbered(left, width, left_dir)
    _check_numbered(right, width, right_dir)
    return left, right


def _oxts_sensors(rec: np.ndarray, t_s: np.ndarray) -> tuple[ImuSamples, GpsFixes, OxtsExtra]:
    """IMU (ax ay az, wx wy wz), GPS and the extra OXTS fields from (N, 30) records.

    GPS ``p_enu_m`` is east/north/up about the first record in the devkit's Mercator level
    frame, i.e. the frame of the OXTS ground truth (:func:`lla_to_level_m`), so that GPS
    minus ground truth is zero for this RTK-grade input. (A WGS84 tangent-plane ENU,
    :func:`odofuse.core.geodesy.lla_to_enu`, differs from it by ~0.2 % in scale at KITTI's
    latitude because the devkit uses a sphere of radius 6378137 m.)
    """
    imu = ImuSamples(t_s=t_s, accel_mps2=rec[:, 11:14], gyro_radps=rec[:, 17:20])
    lla = rec[:, 0:3]
    gps = GpsFixes(t_s=t_s, lla_deg_deg_m=lla, p_enu_m=lla_to_level_m(lla, lla[0]))
    # posmode, velmode, orimode = -1: the logger filled the record in (no packet arrived)
    filled = np.any(rec[:, 27:30] < 0, axis=1)
    extra = OxtsExtra(rpy_rad=rec[:, 3:6].copy(), v_enu_mps=rec[:, [7, 6, 10]].copy(),
                      filled=filled, pos_accuracy_m=rec[:, 23].copy())
    return imu, gps, extra


def _frames(left: list[Path], right: list[Path], idx: np.ndarray) -> StereoFrames:
    return StereoFrames(tuple(left[i] for i in idx), tuple(right[i] for i in idx), read_gray)


# ------------------------------------------------------------------------ odometry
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
        :data:`ODOMETRY_TO_RAW` + odometry frame index.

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
    fp = _Fingerprint()
    left, right = _stereo_paths(seq_dir / "image_0", seq_dir / "image_1", 6)
    times = kitti.read_times(seq_dir / "times.txt")
    if len(times) < len(left):
        raise DataFormatError(f"{len(times)} timestamps but {len(left)} images in "
                              f"{seq_dir / 'image_0'}", seq_dir / "times.txt")
    idx = _select(len(left), first, last, step, f"{seq_dir / 'image_0'}")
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
        gt = Trajectory(t_s, _rebase(T[idx]), "cam0_first", "cam0")
        fp.file(poses_path)
    T_cam0_imu = imu = gps = extra = None
    if raw_root is not None:
        T_cam0_imu, rec = _raw_for_odometry(Path(raw_root), sequence, idx, fp)
        imu, gps, extra = _oxts_sensors(rec, t_s)
    calib = kitti.stereo_calib_from_projections(P["P0"], P["P1"], png_size_px(left[0]),
                                                T_cam0_imu)
    fp.data({"loader": "kitti_odometry", "sequence": sequence, "frames": idx.tolist(),
             "raw": raw_root is not None})
    return Sequence(name=f"kitti_odometry/{sequence}", t_s=t_s, frames=_frames(left, right, idx),
                    calib=calib, imu=imu, gps=gps, ground_truth=gt, oxts=extra,
                    fingerprint=fp.hexdigest(),
                    source=f"{seq_dir} frames {idx[0]}..{idx[-1]} step {step}"
                    + (f" + raw {raw_root}" if raw_root is not None else ""))


def _raw_for_odometry(raw_root: Path, sequence: str, idx: np.ndarray,
                      fp: _Fingerprint) -> tuple[np.ndarray, np.ndarray]:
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
    fp.files([oxts_dir / "data" / f"{r.start + i:010d}.txt" for i in idx])
    return calib.T_cam0_imu, rec[r.start + idx]


# ----------------------------------------------------------------------------- raw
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
    the selected records. IMU and GPS share ``t_s`` (one record per frame, 10 Hz). A
    ``speed/speed.txt`` (vehicle speed, :mod:`odofuse.io.speed_files`: the synthetic drive
    writes one) is read into ``speed``.
    """
    root = Path(root)
    date_dir = root / date
    drive_dir = date_dir / f"{date}_drive_{drive}_sync"
    if not drive_dir.is_dir():
        raise DataFormatError(f"missing folder; {date_dir} {holds(date_dir)}", drive_dir)
    fp = _Fingerprint()
    oxts_dir = drive_dir / "oxts"
    rec = kitti.read_oxts(oxts_dir)
    t_ns = kitti.read_raw_timestamps_ns(oxts_dir / "timestamps.txt")
    if len(t_ns) != len(rec):
        raise DataFormatError(f"{len(t_ns)} timestamps but {len(rec)} records in "
                              f"{oxts_dir / 'data'}", oxts_dir / "timestamps.txt")
    left, right, cam_t_ns = _raw_images(drive_dir, len(rec))
    oxts_t_ns = t_ns
    if left:
        t_ns = cam_t_ns
        calib = kitti.read_raw_calib(date_dir)
        fp.files([drive_dir / "image_00" / "timestamps.txt"])
    else:
        calib = _optional_raw_calib(date_dir)
    idx = _select(len(rec), first, last, step, f"{oxts_dir / 'data'}")
    frames = _frames(left, right, idx) if left else None
    if frames is not None:
        fp.files(list(frames.left_paths) + list(frames.right_paths))
    fp.files(sorted(date_dir.glob("calib_*.txt")) + [oxts_dir / "timestamps.txt"])
    fp.files([oxts_dir / "data" / f"{i:010d}.txt" for i in idx])
    fp.data({"loader": "kitti_raw", "date": date, "drive": drive, "frames": idx.tolist()})
    t_s = (t_ns[idx] - t_ns[idx[0]]).astype(float) * 1e-9
    if frames is not None:
        T_c_i = calib.T_cam0_imu
        T_level_imu = _truth_at_camera_times(rec, oxts_t_ns, t_ns[idx])
        rec = rec[idx]
        gt = Trajectory(t_s, T_c_i @ _rebase(T_level_imu) @ inv_T(T_c_i), "cam0_first", "cam0")
    else:
        rec = rec[idx]
        T_level_imu = oxts_to_T_level_imu(rec[:, 0:3], rec[:, 3:6])
        gt = Trajectory(t_s, T_level_imu, "level", "imu")
    imu, gps, extra = _oxts_sensors(rec, t_s)
    speed = _wheel_speed(drive_dir, t_ns, idx)
    if speed is not None:
        fp.file(drive_dir / SPEED_FILE)
    return Sequence(name=f"kitti_raw/{date}_drive_{drive}", t_s=t_s, frames=frames, calib=calib,
                    imu=imu, gps=gps, ground_truth=gt, oxts=extra, fingerprint=fp.hexdigest(),
                    source=f"{drive_dir} frames {idx[0]}..{idx[-1]} step {step}", speed=speed,
                    t0_unix_s=float(t_ns[idx[0]]) * 1e-9)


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
    left, right = _stereo_paths(left_dir / "data", right_dir / "data", 10)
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


# ----------------------------------------------------------------------- synthetic
def synthetic_key(params: SyntheticParams, seed: int, code: str = "") -> str:
    """sha256 of canonical JSON over the parameters, the seed, the generator version and
    ``code``, a fingerprint of the generator's code (the pipeline passes one, so that a
    changed renderer regenerates the drive)."""
    doc = {"params": dataclasses.asdict(params), "seed": int(seed), "version": GENERATOR_VERSION}
    if code:
        doc["code"] = code
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def load_synthetic(cache_dir: Path, params: SyntheticParams, seed: int,
                   code: str = "", n_jobs: int = 1, first: int = 0, last: int | None = None,
                   step: int = 1, progress: Callable[[int], Any] | None = None) -> Sequence:
    """Generate (once) and load the synthetic drive of ``params`` and ``seed``.

    The drive lives in ``cache_dir/synthetic/<synthetic_key>/`` in KITTI raw layout. It is
    written atomically: generated into a temporary folder beside the target, then renamed;
    when another process created the target meanwhile, ours is discarded. While this
    process runs it holds the drive's ``.lock-<key>`` shared (the images are read lazily;
    the cache pruner skips a held drive) until :func:`odofuse.io.locks.release_held`. It is
    read back
    with :func:`load_kitti_raw`, the reader of real data (frames ``first..last`` by
    ``step``). A drive with frame jitter or a camera-IMU calibration error holds its true
    camera poses (``poses_cam0.txt``, at the camera times): they replace the OXTS poses
    turned through the written ``T_cam0_imu``.
    ``progress(total)``, called only when the drive is generated, makes a bar with
    ``update(n)`` and ``close()`` for its frames.
    """
    parent = Path(cache_dir) / "synthetic"
    target = parent / synthetic_key(params, seed, code)
    # the images are read lazily, for as long as this process runs: the cache pruner
    # (odofuse mode=cache) leaves a drive alone while its lock is held
    hold_shared(parent / f".lock-{target.name}")
    if not target.is_dir():
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name[:12]}.", dir=parent))
        log.info("dataset: generating the synthetic drive (%d stereo frames) in %s",
                 params.n_frames, target)
        bar = None
        try:
            bar = progress(params.n_frames) if progress is not None else None
            generate_drive(tmp, params, np.random.default_rng(seed), n_jobs=n_jobs,
                           progress=bar.update if bar is not None else None)
            doc = {"params": dataclasses.asdict(params), "seed": int(seed),
                   "version": GENERATOR_VERSION}
            (tmp / "manifest.json").write_text(json.dumps(doc, sort_keys=True, indent=1))
            os.rename(tmp, target)
        except OSError:
            if not target.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
                raise
        finally:
            if bar is not None:
                bar.close()
            shutil.rmtree(tmp, ignore_errors=True)
    _touch(target)
    seq = load_kitti_raw(target, params.date, params.drive, first, last, step)
    drive_dir = target / params.date / f"{params.date}_drive_{params.drive}_sync"
    idx = first + step * np.arange(len(seq.t_s))  # the selection load_kitti_raw checked
    seq = _camera_time_truth(seq, drive_dir / CAMERA_POSES_FILE, idx)
    return dataclasses.replace(seq, name=f"synthetic/seed{seed}", source=f"{target}")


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


def _touch(folder: Path) -> None:
    """Mark ``folder`` as used now (its mtime: the cache pruner removes the least recently
    used first); a read-only cache is left as it is."""
    try:
        os.utime(folder)
    except OSError:
        pass


def _camera_time_truth(seq: Sequence, path: Path, idx: np.ndarray) -> Sequence:
    """``seq`` with its ground truth read from ``path`` (KITTI poses of every frame at the
    camera times) for the selected frames ``idx``, when that file exists."""
    if not path.is_file() or seq.ground_truth is None or seq.frames is None:
        return seq
    T = kitti.read_poses(path)
    if len(T) <= int(idx[-1]):
        raise DataFormatError(f"{len(T)} poses but frame {idx[-1]} selected", path)
    fp = _Fingerprint()
    fp.data({"base": seq.fingerprint})
    fp.file(path)
    gt = Trajectory(seq.t_s, _rebase(T[idx]), "cam0_first", "cam0")
    return dataclasses.replace(seq, ground_truth=gt, fingerprint=fp.hexdigest())
