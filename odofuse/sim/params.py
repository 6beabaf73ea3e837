"""Settings of a synthetic drive, one small frozen dataclass per part (``dataset.synthetic.*``).

:class:`SyntheticParams` is composed of the camera rig (``camera``), the route and its road
(``route``), the IMU (``imu``), the wheel-speed sensor (``speed``), the errors of the
written calibration (``calib_error``) and the drive's place and time (``geo``). Each part
checks its own ranges (:func:`odofuse.core.checks.check`) and names the full config key in
its messages; :class:`SyntheticParams` checks what relates two parts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from odofuse.core.checks import (
    Rule,
    above,
    all_of,
    at_least,
    between,
    check,
    finite,
    one_of,
    require,
)
from odofuse.core.noise import IMU_GRADES

__all__ = ["KEY", "CameraRig", "Route", "ImuSim", "WheelSpeedSim", "CalibErrors", "GeoTime",
           "SyntheticParams"]

KEY = "dataset.synthetic"
"""The config key of :class:`SyntheticParams`."""


def _power_of_two(lo: int) -> Rule:
    return Rule(lambda x: int(x) == x and x >= lo and not int(x) & (int(x) - 1),
                f"a power of two >= {lo}")


def _rpy_within(bound_deg: float) -> Rule:
    def test(x: Any) -> bool:
        a = np.asarray(x, dtype=float)
        return a.shape == (3,) and bool(np.all(np.isfinite(a))) and bool(
            np.all(np.abs(a) <= bound_deg))

    return Rule(test, f"[roll, pitch, yaw] in degrees within +-{bound_deg:g}")


@dataclass(frozen=True)
class CameraRig:
    """The rectified stereo rig and its images (``dataset.synthetic.camera``; KITTI-like).

    Attributes
    ----------
    image_width_px, image_height_px : image size (px), each >= 8.
    fx_px, fy_px, cx_px, cy_px : intrinsics of both rectified cameras (px).
    baseline_m : cam1 is cam0 shifted by this along cam0's x axis (m, > 0).
    noise_std_dn : std of the Gaussian sensor noise added to each pixel, in digital numbers
        (grey levels of the 8-bit image), independent per pixel and frame.
    texture_size_px : side of the world's periodic ground and facade textures (texels, a
        power of two >= 64).
    render_images : False writes a drive without images (IMU, OXTS, wheel speed only).
    frame_jitter_std_s : each camera time is the OXTS time plus ``N(0, std^2)`` (s, clipped
        to a quarter frame; at most a tenth of the frame interval); 0: the images share the
        OXTS times.
    """

    image_width_px: int = 1241
    image_height_px: int = 376
    fx_px: float = 718.856
    fy_px: float = 718.856
    cx_px: float = 607.1928
    cy_px: float = 185.2157
    baseline_m: float = 0.54
    noise_std_dn: float = 1.0
    texture_size_px: int = 2048
    render_images: bool = True
    frame_jitter_std_s: float = 0.0

    def __post_init__(self) -> None:
        check(self, f"{KEY}.camera", image_width_px=at_least(8), image_height_px=at_least(8),
              fx_px=above(0), fy_px=above(0), cx_px=finite(), cy_px=finite(),
              baseline_m=all_of(finite(), above(0)), noise_std_dn=all_of(finite(), at_least(0)),
              texture_size_px=_power_of_two(64))

    @property
    def K(self) -> np.ndarray:
        """(3, 3) intrinsics of the rectified cameras."""
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px],
                         [0.0, 0.0, 1.0]])

    @property
    def image_size_px(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return self.image_width_px, self.image_height_px


@dataclass(frozen=True)
class Route:
    """The drive's length, speed profile and road (``dataset.synthetic.route``).

    Attributes
    ----------
    n_frames : OXTS records and stereo frames (>= 2). rate_hz : their rate (Hz).
    max_speed_mps : top speed (m/s; lower where the acceleration bound needs it).
    max_accel_mps2 : bound on the speed profile's acceleration (m/s^2).
    rest_start_s : standstill at the start (s; at most 0.3 of the drive).
    legs : repeats of accelerate-cruise-brake-stand with two turns each (1: one
        accelerate-cruise-brake-stop-start profile with two turns).
    max_grade_pct : steepest road grade on the path (%, 0..15; 0: flat ground).
    max_bank_pct : superelevation in curves (%, 0..15; 0: none).
    road : ``"street"`` (a city street: buildings, parked cars and poles beside a 12 m
        road, the stop-and-go profile above) or ``"highway"`` (a 24 m carriageway driven at
        ``max_speed_mps`` from the first frame, two gentle curves, guard rails and lamp posts
        at its edges, houses 25-90 m off and large blocks farther; needs ``legs = 1`` and
        ``rest_start_s = 0``).
    """

    n_frames: int = 300
    rate_hz: float = 10.0
    max_speed_mps: float = 10.0
    max_accel_mps2: float = 3.5
    rest_start_s: float = 3.0
    legs: int = 1
    max_grade_pct: float = 0.0
    max_bank_pct: float = 0.0
    road: str = "street"

    def __post_init__(self) -> None:
        check(self, f"{KEY}.route", n_frames=at_least(2), rate_hz=all_of(finite(), above(0)),
              max_speed_mps=all_of(finite(), at_least(0)),
              max_accel_mps2=all_of(finite(), at_least(0)),
              rest_start_s=all_of(finite(), at_least(0)), legs=at_least(1),
              max_grade_pct=between(0.0, 15.0), max_bank_pct=between(0.0, 15.0),
              road=one_of("street", "highway"))
        require(self.road == "street" or (self.legs == 1 and self.rest_start_s == 0),
                f"{KEY}.route.road=highway: a highway is driven at speed from the first frame "
                f"in one leg, so it needs legs=1 and rest_start_s=0 (got legs={self.legs}, "
                f"rest_start_s={self.rest_start_s})")


@dataclass(frozen=True)
class ImuSim:
    """The IMU and how it sits in the car (``dataset.synthetic.imu``).

    Attributes
    ----------
    grade : ``"custom"`` (the four figures below: a constant bias drawn once per axis and
        white noise per sample) or a grade of :data:`odofuse.core.noise.IMU_GRADES`
        (``oxts_rt3003``, ``tactical_mems``, ``consumer_mems``), whose datasheet figures and
        Gauss-Markov bias random walk replace them.
    accel_noise_std_mps2, gyro_noise_std_radps : std of the white noise added to each sample
        (m/s^2, rad/s), at the sample rate ``route.rate_hz``. A per-sample std, not a
        density: the density it stands for is ``std * sqrt(1 / rate_hz)``.
    accel_bias_mps2, gyro_bias_radps : std of the constant per-axis bias (m/s^2, rad/s).
        The defaults of these four are a consumer MEMS IMU.
    bias_tau_s : correlation time of a grade's bias random walk (s, > 0).
    rates : what a record's angular rate is: ``"instantaneous"``, the rate at the record's
        time, or ``"interval_mean"``, the mean rate over the interval since the previous
        record (the rotation between the two records over their time apart; the first
        record keeps its instantaneous rate), as KITTI's synced OXTS records carry it
        (decision 0005). The accelerations are instantaneous either way.
    mount_rpy_deg : the IMU turned in the car, ``R_car_imu = Rz(yaw) Ry(pitch) Rx(roll)``
        (deg, each within +-45).
    height_m : height of the IMU above the ground (m).
    """

    grade: str = "custom"
    accel_noise_std_mps2: float = 0.02
    accel_bias_mps2: float = 0.05
    gyro_noise_std_radps: float = 0.001
    gyro_bias_radps: float = 0.0005
    bias_tau_s: float = 600.0
    rates: str = "instantaneous"
    mount_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    height_m: float = 0.93

    def __post_init__(self) -> None:
        nonneg = all_of(finite(), at_least(0))
        check(self, f"{KEY}.imu", grade=one_of("custom", *IMU_GRADES),
              accel_noise_std_mps2=nonneg, accel_bias_mps2=nonneg, gyro_noise_std_radps=nonneg,
              gyro_bias_radps=nonneg, bias_tau_s=all_of(finite(), above(0)),
              rates=one_of("instantaneous", "interval_mean"),
              mount_rpy_deg=_rpy_within(45.0), height_m=all_of(finite(), above(0)))


@dataclass(frozen=True)
class WheelSpeedSim:
    """The wheel-speed sensor (``dataset.synthetic.speed``): it reads ``1 + scale_error``
    times the car's true forward speed plus white noise, and exactly 0 at standstill.

    Attributes
    ----------
    scale_error : relative scale error (a fraction, within -0.5..0.5).
    noise_std_mps : std of the white noise added to each sample (m/s, >= 0).
    """

    scale_error: float = 0.01
    noise_std_mps: float = 0.05

    def __post_init__(self) -> None:
        check(self, f"{KEY}.speed", scale_error=between(-0.5, 0.5, open_lo=True, open_hi=True),
              noise_std_mps=all_of(finite(), at_least(0)))


@dataclass(frozen=True)
class CalibErrors:
    """Errors of the drive's written ``calib_*.txt`` (``dataset.synthetic.calib_error``); the
    images, IMU, OXTS and ground truth use the true calibration, as a real rig's would.

    Attributes
    ----------
    baseline_pct : written baseline = true ``* (1 + pct / 100)`` (%, within +-5).
    principal_px : added to the written ``cx`` and ``cy`` of both cameras (px, within +-20).
    cam_imu_deg : the written camera yawed by this about the IMU's z axis (up; positive
        turns its view to the left), about its own centre (deg, within +-5).
    """

    baseline_pct: float = 0.0
    principal_px: float = 0.0
    cam_imu_deg: float = 0.0

    def __post_init__(self) -> None:
        check(self, f"{KEY}.calib_error", baseline_pct=between(-5.0, 5.0),
              principal_px=between(-20.0, 20.0), cam_imu_deg=between(-5.0, 5.0))


@dataclass(frozen=True)
class GeoTime:
    """Where and when the drive is (``dataset.synthetic.geo``).

    Attributes
    ----------
    origin_lat_deg, origin_lon_deg, origin_alt_m : the first IMU position (WGS84).
    date, drive : the KITTI raw names of the drive's folders.
    start_time : time of the first OXTS record (ISO 8601).
    """

    origin_lat_deg: float = 49.0
    origin_lon_deg: float = 8.4
    origin_alt_m: float = 110.0
    date: str = "2030_01_01"
    drive: str = "0001"
    start_time: str = "2030-01-01T12:00:00"

    def __post_init__(self) -> None:
        check(self, f"{KEY}.geo", origin_lat_deg=between(-90.0, 90.0),
              origin_lon_deg=between(-180.0, 180.0), origin_alt_m=finite())


@dataclass(frozen=True)
class SyntheticParams:
    """A synthetic drive (``dataset.synthetic``; the defaults: ~30 s at 10 Hz, KITTI-like
    camera, consumer MEMS IMU, flat ground, no calibration error). See :mod:`odofuse.sim`."""

    camera: CameraRig = field(default_factory=CameraRig)
    route: Route = field(default_factory=Route)
    imu: ImuSim = field(default_factory=ImuSim)
    speed: WheelSpeedSim = field(default_factory=WheelSpeedSim)
    calib_error: CalibErrors = field(default_factory=CalibErrors)
    geo: GeoTime = field(default_factory=GeoTime)

    def __post_init__(self) -> None:
        limit_s = 0.1 / self.route.rate_hz  # a tenth of the frame interval
        check(self.camera, f"{KEY}.camera", frame_jitter_std_s=between(0.0, limit_s))

    def with_parts(self, **parts: Mapping[str, Any]) -> SyntheticParams:
        """A copy with fields of its parts replaced:
        ``p.with_parts(route={"n_frames": 40}, imu={"grade": "tactical_mems"})``."""
        return dataclasses.replace(self, **{name: dataclasses.replace(getattr(self, name), **kw)
                                            for name, kw in parts.items()})
