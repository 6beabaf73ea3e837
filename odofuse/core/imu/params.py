"""The settings of the IMU step (config group ``imu``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from odofuse.core.checks import (
    Rule,
    above,
    all_of,
    at_least,
    at_most,
    check,
    finite,
    one_of,
    optional,
)
from odofuse.core.strapdown import INTEGRATIONS

__all__ = ["ImuParams"]

_POSITIVE = all_of(above(0), finite())
_POSITIVE_FIELDS = ("gravity_mps2", "rest_window_s", "rest_accel_std_mps2",
                    "rest_gyro_std_radps", "rest_gyro_max_radps", "rest_min_s",
                    "rest_max_gps_speed_mps", "level_window_s", "gps_window_s",
                    "course_window_s", "heading_horizon_s", "align_window_s",
                    "fused_align_window_s", "align_tilt_prior_rad", "mount_window_s",
                    "mount_min_speed_mps")


def _is_rpy_deg(value: object) -> bool:
    rpy = np.asarray(value, dtype=float)
    return rpy.shape == (3,) and bool(np.all(np.isfinite(rpy))) and bool(np.all(abs(rpy) <= 180))


_RPY_DEG = Rule(_is_rpy_deg, "[roll, pitch, yaw] in degrees within +-180")


@dataclass(frozen=True)
class ImuParams:
    """IMU dead-reckoning parameters (config group ``imu``).

    Attributes
    ----------
    bias : ``"rest"`` (estimate from the initial rest interval) or ``"none"``.
    bias_test_prob : a rest bias is kept only where it lies beyond its own noise at this
        probability (chi-square, :func:`odofuse.core.imu.rest.bias_noise`), else zero;
        ``None`` keeps it always (the thesis).
    rest_s : seconds at the start used as the rest interval; ``None`` = auto-detect
        (:func:`odofuse.core.imu.detect_rest_interval`).
    init_source : ``"gps"`` (default), ``"ground_truth"`` (only when asked) or ``"rest"``.
    gravity_mps2 : magnitude of gravity removed in the level frame.
    integration : ``"trapezoid"`` (velocity and position) or ``"thesis"`` (position by
        ``p += v dt``); see :mod:`odofuse.core.strapdown`.
    rest_window_s, rest_accel_std_mps2, rest_gyro_std_radps, rest_gyro_max_radps,
    rest_min_s : rest detection (window width; thresholds on the per-axis standard deviation
        of the specific force and rate in the window, and on the mean rate; shortest
        interval accepted).
    rest_max_gps_speed_mps : an auto-detected rest interval is rejected when the GPS fixes
        inside it move faster than this (a smooth drive at constant velocity looks like rest
        to an IMU).
    level_window_s : seconds of accelerometer averaged for levelling when there is no rest.
    level : roll/pitch from accelerometer levelling (True) or assumed zero, as the thesis
        (False; the rest bias then also absorbs the tilt: mean at rest minus ``g e_z``).
    gps_window_s : seconds of GPS fixes fitted for the initial position and velocity.
    course_window_s, min_speed_mps : course-over-ground fit window and the speed above which
        a fix's course enters the heading estimate (:func:`odofuse.core.imu.gps_heading`).
    heading_horizon_s : seconds after the first such fix over which their courses are
        combined (carried back to the first sample by the gyro).
    motion_align : in-motion alignment when the drive does not start at rest
        (:func:`odofuse.core.imu.align_in_motion`): roll/pitch from the accelerometer minus
        the acceleration the GPS track shows, with heading, position and velocity, in one
        least-squares fit.
    align_window_s : seconds of fixes, from the first one, that the initial state of the
        models without GPS (IMU alone, vision+IMU) may use at all: every fit of it (the
        in-motion alignment, the course heading, the position and velocity) sees only
        those (:func:`odofuse.core.imu.initial_fixes`). It is all the GPS such a model sees.
    fused_align_window_s : seconds of fixes the in-motion alignment fits for the initial
        state of the models that fuse GPS (IMU+GPS, all three), which see every fix anyway;
        their course heading is not cut short either.
    align_tilt_prior_rad : prior std of the roll/pitch correction of that fit (about the
        levelling of the first ``level_window_s``); it keeps short drives on the levelling.
    mounting : the IMU's rotation in the car (:mod:`odofuse.core.mounting`): ``"given"``
        (``mount_rpy_deg``; zero: the IMU's axes are the car's) or ``"estimate"`` (from
        gravity, the GPS course and the non-holonomic constraint,
        :func:`odofuse.core.mounting.estimate_mounting`). The samples are turned into the
        car frame before anything else uses them.
    mount_rpy_deg : roll, pitch, yaw (deg) of ``R_car_imu`` with ``mounting="given"``.
    mount_window_s : seconds per window of the estimate's attitude fit.
    mount_min_speed_mps : speed above which the direction of travel enters the estimate.
    """

    bias: str = "rest"
    bias_test_prob: float | None = 0.999
    rest_s: float | None = None
    init_source: str = "gps"
    gravity_mps2: float = 9.81
    integration: str = "trapezoid"
    rest_window_s: float = 1.0
    rest_accel_std_mps2: float = 0.08
    rest_gyro_std_radps: float = 0.003
    rest_gyro_max_radps: float = 0.005
    rest_min_s: float = 1.0
    rest_max_gps_speed_mps: float = 2.0
    level: bool = True
    level_window_s: float = 2.0
    gps_window_s: float = 2.0
    course_window_s: float = 4.0
    min_speed_mps: float = 1.0
    heading_horizon_s: float = 30.0
    motion_align: bool = True
    align_window_s: float = 5.0
    fused_align_window_s: float = 15.0
    align_tilt_prior_rad: float = 0.02
    mounting: str = "given"
    mount_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_window_s: float = 30.0
    mount_min_speed_mps: float = 2.0

    def for_gps_models(self) -> ImuParams:
        """These settings as the initial state of the models that fuse GPS reads them: the
        in-motion alignment fits ``fused_align_window_s`` of the fixes."""
        return dataclasses.replace(self, align_window_s=self.fused_align_window_s)

    def __post_init__(self) -> None:
        check(self, "imu", bias=one_of("rest", "none"),
              init_source=one_of("gps", "ground_truth", "rest"),
              integration=one_of(*INTEGRATIONS), mounting=one_of("given", "estimate"),
              mount_rpy_deg=_RPY_DEG, rest_s=optional(_POSITIVE),
              bias_test_prob=optional(all_of(above(0), at_most(1))),
              **dict.fromkeys(_POSITIVE_FIELDS, _POSITIVE),
              min_speed_mps=all_of(at_least(0), finite()))
