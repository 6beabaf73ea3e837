"""What every dataset reader shares: the content fingerprint, the frame selection and the
KITTI layout's stereo image lists and OXTS sensors."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from odofuse.core.geodesy import lla_to_level_m
from odofuse.core.geometry import inv_T
from odofuse.core.types import GpsFixes, ImuSamples
from odofuse.data.sequence import OxtsExtra, StereoFrames
from odofuse.errors import ConfigError, DataFormatError, MissingDataError
from odofuse.io import kitti
from odofuse.vision.image_io import read_gray

__all__ = ["KITTI_IMU_GRADE", "KITTI_IMU_RATES", "Fingerprint", "check_selection",
           "oxts_sensors", "rebase", "select_frames", "stereo_frames", "stereo_paths"]

KITTI_IMU_GRADE = "oxts_rt3003"
"""The IMU of KITTI's car (Geiger et al. 2013): an OXTS RT3003, a grade of
:data:`odofuse.core.noise.IMU_GRADES` (``Sequence.imu_grade`` of every KITTI drive with OXTS
records)."""

KITTI_IMU_RATES = "interval_mean"
"""What a synced OXTS record's angular rate is: the mean rate over the interval since the
previous record (decision 0005; ``Sequence.imu_rates``)."""


class Fingerprint:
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


def select_frames(n: int, first: int, last: int | None, step: int, where: str) -> np.ndarray:
    """Frame indices ``first..last`` (inclusive) by ``step`` within ``0..n-1``."""
    check_selection(first, last, step)
    last = n - 1 if last is None else last
    if first >= n or last >= n:
        raise MissingDataError(f"frames {first}..{last} requested but {where} has only "
                               f"frames 0..{n - 1}")
    return np.arange(first, last + 1, step)


def rebase(T: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses expressed in the frame of the first: ``inv(T[0]) @ T``."""
    return inv_T(T[0]) @ T


def _check_numbered(paths: list[Path], width: int, folder: Path) -> None:
    for k, p in enumerate(paths):
        if p.stem != f"{k:0{width}d}":
            raise DataFormatError(f"images not numbered 0..N-1: expected {k:0{width}d}.png at "
                                  f"position {k}, found {p.name}", folder)


def stereo_paths(left_dir: Path, right_dir: Path, width: int) -> tuple[list[Path], list[Path]]:
    left, right = kitti.list_files(left_dir, ".png"), kitti.list_files(right_dir, ".png")
    if len(left) != len(right):
        raise DataFormatError(f"{len(left)} images in {left_dir} but {len(right)} in "
                              f"{right_dir}", left_dir.parent)
    if not left:
        raise DataFormatError("no images", left_dir)
    _check_numbered(left, width, left_dir)
    _check_numbered(right, width, right_dir)
    return left, right


def oxts_sensors(rec: np.ndarray, t_s: np.ndarray, records_per_sample: int = 1
                 ) -> tuple[ImuSamples, GpsFixes, OxtsExtra]:
    """IMU (ax ay az, wx wy wz), GPS and the extra OXTS fields from (N, 30) records.

    GPS ``p_enu_m`` is east/north/up about the first record in the devkit's Mercator level
    frame, i.e. the frame of the OXTS ground truth (:func:`lla_to_level_m`), so that GPS
    minus ground truth is zero for this RTK-grade input. (A WGS84 tangent-plane ENU,
    :func:`odofuse.core.geodesy.lla_to_enu`, differs from it by ~0.2 % in scale at KITTI's
    latitude because the devkit uses a sphere of radius 6378137 m.)
    """
    imu = ImuSamples(t_s=t_s, accel_mps2=rec[:, 11:14], gyro_radps=rec[:, 17:20],
                     records_per_sample=records_per_sample)
    lla = rec[:, 0:3]
    gps = GpsFixes(t_s=t_s, lla_deg_deg_m=lla, p_enu_m=lla_to_level_m(lla, lla[0]))
    # posmode, velmode, orimode = -1: the logger filled the record in (no packet arrived)
    filled = np.any(rec[:, 27:30] < 0, axis=1)
    extra = OxtsExtra(rpy_rad=rec[:, 3:6].copy(), v_enu_mps=rec[:, [7, 6, 10]].copy(),
                      filled=filled, pos_accuracy_m=rec[:, 23].copy())
    return imu, gps, extra


def stereo_frames(left: list[Path], right: list[Path], idx: np.ndarray) -> StereoFrames:
    return StereoFrames(tuple(left[i] for i in idx), tuple(right[i] for i in idx), read_gray)

