"""The typed data model every step reads: a :class:`Sequence` of synchronised sensor data.

A dataset loader (``odofuse.data.loaders``) builds a ``Sequence``; steps ask it for what
they need with ``require_*`` so that a missing sensor is a clear :class:`MissingDataError`.
Images are loaded lazily, one frame at a time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from odofuse.core.types import GpsFixes, ImuSamples, SpeedSamples, StereoCalib, Trajectory
from odofuse.errors import MissingDataError, OdofuseError

__all__ = ["IMU_RATES", "StereoFrames", "Sequence", "OxtsExtra"]

IMU_RATES = ("interval_mean", "instantaneous")
"""What an IMU sample's angular rate can be (``Sequence.imu_rates``)."""

ImageReader = Callable[[Path], np.ndarray]


@dataclass(frozen=True)
class StereoFrames:
    """Lazy access to rectified grayscale stereo pairs.

    Attributes
    ----------
    left_paths, right_paths : image files of cam0 and cam1, frame ``i`` at index ``i``.
    reader : function ``path -> (H, W) uint8`` that raises ``DataFormatError`` naming the
        file when it cannot read it (``odofuse.vision.image_io.read_gray``).
    """

    left_paths: tuple[Path, ...]
    right_paths: tuple[Path, ...]
    reader: ImageReader = field(repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.left_paths) != len(self.right_paths):
            raise MissingDataError(
                f"stereo frames: {len(self.left_paths)} left images but "
                f"{len(self.right_paths)} right images"
            )

    def __len__(self) -> int:
        return len(self.left_paths)

    def left(self, i: int) -> np.ndarray:
        """(H, W) uint8 image of cam0 at frame ``i``."""
        return self.reader(self.left_paths[i])

    def right(self, i: int) -> np.ndarray:
        """(H, W) uint8 image of cam1 at frame ``i``."""
        return self.reader(self.right_paths[i])

    def pair(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(left, right)`` of frame ``i``."""
        return self.left(i), self.right(i)


@dataclass(frozen=True)
class OxtsExtra:
    """OXTS fields beyond IMU and position, per frame (not for use as a sensor input).

    Attributes
    ----------
    rpy_rad : (N, 3) roll, pitch, yaw of the IMU in the local level (ENU) frame.
    v_enu_mps : (N, 3) velocity east, north, up (m/s).
    filled : (N,) bool, records the KITTI logger filled in: no OXTS packet arrived, so the
        position, velocity and inertial modes are ``-1`` and every other value is made up
        (e.g. records 0-11 of 2011_09_30_drive_0020). None: not known (all real).
    pos_accuracy_m : (N,) the OXTS solution's own position accuracy (m, its
        ``pos_accuracy`` field: centimetres with RTK, metres to tens of metres without), or
        None when not known.
    """

    rpy_rad: np.ndarray
    v_enu_mps: np.ndarray
    filled: np.ndarray | None = None
    pos_accuracy_m: np.ndarray | None = None

    def filled_mask(self) -> np.ndarray:
        """(N,) bool: :attr:`filled`, or all False when unknown."""
        if self.filled is None:
            return np.zeros(len(self.rpy_rad), bool)
        return np.asarray(self.filled, bool)


@dataclass(frozen=True)
class Sequence:
    """Synchronised data of one drive (one timestamp per frame / OXTS record).

    Attributes
    ----------
    name : e.g. ``"kitti_odometry/06"`` or ``"synthetic/seed0"``.
    t_s : (N,) frame timestamps in seconds from the first frame.
    frames, calib, imu, gps, ground_truth : each ``None`` where the dataset lacks it.
        ``ground_truth`` is ``T_cam0first_cam0`` when the dataset has cameras, else
        ``T_level_imu`` (local level ENU frame at the first fix).
    oxts : extra OXTS fields (true attitude, velocity) where available.
    speed : forward speed of the vehicle (wheel odometry, CAN bus) where recorded.
    t0_unix_s : the time of ``t_s = 0`` on the Unix clock (s, UTC as the dataset states it),
        or None where the dataset keeps no absolute time (it puts an NMEA log's fixes on
        the drive's clock, ``gps.nmea_path``).
    fingerprint : sha256 over the raw files read (content, not mtimes), for the cache.
    source : free-form provenance, e.g. the root folder and frame range.
    truth_has_orientation : False where ``ground_truth`` holds positions only (a reference
        receiver's fixes): its rotations are the identity, not a truth, and no rotation
        figure may be taken from them.
    platform : what carries the sensors: ``"car"`` (KITTI, the synthetic drives, bags), or
        ``"mav"`` (EuRoC's micro aerial vehicle), for which the fusion step turns the
        car-only constraints (non-holonomic, zero-velocity updates, mounting angles) off.
    truth_level : the true ``T_level_imu`` (gravity-aligned world, origin at the first
        frame's IMU) where the dataset's truth gives one without GPS fixes (EuRoC), else
        None (with GPS it comes from the fixes and ``oxts``).
    imu_grade : the class of the IMU that recorded ``imu``, a name of
        :data:`odofuse.core.noise.IMU_GRADES` (KITTI's OXTS RT3003: ``"oxts_rt3003"``), or
        None where the dataset does not say; the joint filter takes the gyro's yaw bias
        prior from it (``fusion.joint.vo.init_gyro_yaw_bias_sigma_radps``).
    imu_rates : what a sample's angular rate is: ``"interval_mean"``, the mean rate over
        the interval since the previous sample (KITTI's synced OXTS records, decision 0005;
        a bag's IMU messages averaged over each frame interval), ``"instantaneous"``, the
        rate at the sample's time (a synthetic drive's default, EuRoC's window means centred
        on each frame), or None where the dataset does not say. With VO the joint filter
        takes the gyro's end sample for interval means and the trapezoid for instantaneous
        rates (``fusion.joint.vo.gyro_end_weight``, decision 0035).
    imu_gyro_noise_density_radps_per_sqrt_hz : the white-noise density of the recorded
        rates (rad/s/sqrt(Hz)) where the dataset knows it (a synthetic drive: its IMU
        grade's angle random walk, or a custom IMU's per-sample std times
        ``sqrt(1 / rate)``), else None. With VO the joint filter weighs the gyro with it
        (``fusion.joint.vo.gyro_noise_density_radps_per_sqrt_hz``, decision 0035). KITTI
        states none: its synced records err by more than the RT3003's random walk (their
        sampling), and the filter's own figure is the one measured on them.
    """

    name: str
    t_s: np.ndarray
    frames: StereoFrames | None = None
    calib: StereoCalib | None = None
    imu: ImuSamples | None = None
    gps: GpsFixes | None = None
    ground_truth: Trajectory | None = None
    oxts: OxtsExtra | None = None
    fingerprint: str = ""
    source: str = ""
    speed: SpeedSamples | None = None
    t0_unix_s: float | None = None
    truth_has_orientation: bool = True
    platform: str = "car"
    truth_level: Trajectory | None = None
    imu_grade: str | None = None
    imu_rates: str | None = None
    imu_gyro_noise_density_radps_per_sqrt_hz: float | None = None

    def __post_init__(self) -> None:
        from odofuse.core.noise import IMU_GRADES

        if self.imu_grade is not None and self.imu_grade not in IMU_GRADES:
            raise OdofuseError(f"{self.name}: imu_grade {self.imu_grade!r} is not one of "
                               + ", ".join(IMU_GRADES))
        if self.imu_rates is not None and self.imu_rates not in IMU_RATES:
            raise OdofuseError(f"{self.name}: imu_rates {self.imu_rates!r} is not one of "
                               + ", ".join(IMU_RATES))
        density = self.imu_gyro_noise_density_radps_per_sqrt_hz
        if density is not None and not (isinstance(density, int | float)
                                        and not isinstance(density, bool)
                                        and math.isfinite(density) and density > 0):
            raise OdofuseError(f"{self.name}: imu_gyro_noise_density_radps_per_sqrt_hz: "
                               f"expected a finite number > 0 or None, got {density!r}")

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def has_cameras(self) -> bool:
        return self.frames is not None and self.calib is not None

    def _need(self, value: object, what: str, hint: str) -> object:
        if value is None:
            raise MissingDataError(f"{self.name}: this step needs {what}, but {hint}")
        return value

    def require_frames(self) -> StereoFrames:
        return self._need(self.frames, "stereo images", "the dataset has no image folders")

    def require_calib(self) -> StereoCalib:
        return self._need(self.calib, "a stereo calibration", "none was found")

    def require_imu(self) -> ImuSamples:
        return self._need(
            self.imu, "IMU samples", "the dataset has none (odometry sequences need "
            "dataset.raw_root pointing at the KITTI raw data)")

    def require_gps(self) -> GpsFixes:
        return self._need(
            self.gps, "GPS fixes", "the dataset has none (odometry sequences need "
            "dataset.raw_root pointing at the KITTI raw data)")

    def require_ground_truth(self) -> Trajectory:
        return self._need(self.ground_truth, "ground truth poses", "the dataset has none")

    def require_T_cam0_imu(self) -> np.ndarray:
        calib = self.require_calib()
        return self._need(calib.T_cam0_imu, "T_cam0_imu", "the calibration has no IMU extrinsics")
