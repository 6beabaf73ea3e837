"""Settings of the joint ESKF (``fusion.joint.*``): one small frozen part per mechanism.

:class:`JointParams` is composed of the parts, each holding what one mechanism reads: the
IMU's noise (:class:`ImuNoise`, ``fusion.joint.imu``), GPS (:class:`GpsUpdate`), VO
(:class:`VoUpdate`), the speed sensor (:class:`SpeedUpdate`), the process noise beside the
IMU (:class:`MotionNoise`), the initial prior (:class:`InitialPrior`), the non-holonomic
constraint and mounting angles (:class:`Nhc`), zero-velocity updates (:class:`Zupt`), the
bias fault test and recovery (:class:`BiasFault`) and the RTS smoother (:class:`Smoother`).

A noise that enters the process noise as ``Q = sigma^2 dt`` is a density and is named by
its datasheet unit: ``..._noise_density_mps2_per_sqrt_hz`` (m/s^2/sqrt(Hz), the same as
m/s/sqrt(s)), ``..._noise_density_radps_per_sqrt_hz`` (rad/s/sqrt(Hz) = rad/sqrt(s)), a
random walk ``..._per_sqrt_s``. The measured choices behind the defaults are decision
records in ``docs/decisions/`` (cited by number); ``docs/joint_filter.md`` says how each
mechanism works.
"""

from __future__ import annotations

import functools
import typing
from dataclasses import dataclass, field
from typing import Literal

from odofuse.core.checks import (
    above,
    all_of,
    at_least,
    between,
    check,
    finite,
    one_of,
    optional,
    require,
)

__all__ = ["JointParams", "ImuNoise", "GpsUpdate", "VoUpdate", "SpeedUpdate", "MotionNoise",
           "InitialPrior", "Nhc", "Zupt", "BiasFault", "Smoother"]

_PREFIX = "fusion.joint"
_NONNEG = at_least(0)
_NONNEG_FINITE = all_of(finite(), _NONNEG)


def _nonneg(obj: object, part: str, *names: str) -> None:
    """Check that each of ``names`` of ``obj`` is finite and >= 0 (key ``fusion.joint.part``)."""
    check(obj, f"{_PREFIX}.{part}", **dict.fromkeys(names, _NONNEG_FINITE))


@dataclass(frozen=True)
class ImuNoise:
    """The IMU's process noise and sample model (``fusion.joint.imu.*``).

    Attributes
    ----------
    gravity_mps2 : magnitude of gravity (level frame, -z; m/s^2).
    accel_noise_density_mps2_per_sqrt_hz : accelerometer white-noise density
        (m/s^2/sqrt(Hz)); enters the velocity as ``sigma^2 dt`` (decision 0006).
    gyro_noise_density_radps_per_sqrt_hz : gyro white-noise density (rad/s/sqrt(Hz), the
        angle random walk); enters the attitude as ``sigma^2 dt``, without VO (decision 0005).
    accel_bias_rw_mps2_per_sqrt_s, gyro_bias_rw_radps_per_sqrt_s : bias random walks
        (m/s^2/sqrt(s), rad/s/sqrt(s)); enter the biases as ``sigma^2 dt``.
    init_accel_bias_sigma_mps2, init_gyro_bias_sigma_radps : initial bias stds without VO;
        0 keeps the biases fixed, as suits a bias-compensated IMU (decision 0004).
    gyro_end_weight, accel_end_weight : weight of the sample at the end of a frame interval
        (0.5 = trapezoid, 1.0 = end sample), the gyro's without VO (decision 0005). The
        gyro's is one logged record's: a sample averaging n records
        (``ImuSamples.records_per_sample``, ``dataset.step`` n) gets ``1 - (1 - w) / n``.
    skip_gapfilled : ignore gap-filled inertial records: constant velocity over them
        (decision 0012).
    """

    gravity_mps2: float = 9.81
    accel_noise_density_mps2_per_sqrt_hz: float = 0.05
    gyro_noise_density_radps_per_sqrt_hz: float = 0.0003
    accel_bias_rw_mps2_per_sqrt_s: float = 0.0
    gyro_bias_rw_radps_per_sqrt_s: float = 0.0
    init_accel_bias_sigma_mps2: float = 0.0
    init_gyro_bias_sigma_radps: float = 0.0
    gyro_end_weight: float = 0.5
    accel_end_weight: float = 0.5
    skip_gapfilled: bool = True

    def __post_init__(self) -> None:
        _nonneg(self, "imu", "gravity_mps2", "accel_noise_density_mps2_per_sqrt_hz",
                "gyro_noise_density_radps_per_sqrt_hz", "accel_bias_rw_mps2_per_sqrt_s",
                "gyro_bias_rw_radps_per_sqrt_s", "init_accel_bias_sigma_mps2",
                "init_gyro_bias_sigma_radps", "gyro_end_weight", "accel_end_weight")


@dataclass(frozen=True)
class GpsUpdate:
    """GPS position updates behind a chi-square gate (``fusion.joint.gps.*``).

    Attributes
    ----------
    gate_prob : chi-square gate probability (3 dof); 1.0 disables gating.
    max_rejects : consecutive rejections after which a fix is forced in (gate recovery,
        decision 0009).
    vertical_factor : vertical GPS sigma = factor * horizontal sigma.
    skip_gapfilled : ignore fixes stamped on gap-filled inertial records (decision 0012).
    """

    gate_prob: float = 0.9999
    max_rejects: int = 10
    vertical_factor: float = 1.5
    skip_gapfilled: bool = True

    def __post_init__(self) -> None:
        check(self, f"{_PREFIX}.gps", gate_prob=between(0, 1, open_lo=True),
              max_rejects=_NONNEG)
        _nonneg(self, "gps", "vertical_factor")


@dataclass(frozen=True)
class VoUpdate:
    """VO relative-pose updates and the gyro model they call for (``fusion.joint.vo.*``).

    Attributes
    ----------
    init_accel_bias_sigma_mps2, init_gyro_bias_sigma_radps : initial bias stds (at least)
        when VO is fused, whose relative poses make the biases observable; 0 keeps them
        fixed (decision 0004). The gyro's is about the level frame's horizontal axes, and
        about its vertical where the IMU's grade is unknown.
    init_gyro_yaw_bias_sigma_radps : the gyro's initial bias std about the level frame's
        vertical when VO is fused (rad/s). Roll and pitch are seen through gravity as well;
        about the vertical a gyro bias and a VO heading drift are the same difference, and
        only the IMU's grade tells them apart (decision 0031). None (the default): the
        pipeline takes the turn-on and in-run bias of the dataset's IMU grade
        (``Sequence.imu_grade``; KITTI's OXTS RT3003: 2 deg/h;
        :func:`odofuse.fusion.joint.prior.with_imu_grade`), and
        ``init_gyro_bias_sigma_radps`` holds where the dataset names no grade.
    gyro_end_weight : the gyro's end-sample weight when VO is fused. None (the default):
        the dataset's rates say (``Sequence.imu_rates``, decision 0035): 1.0, the end
        sample, for interval means (KITTI's synced OXTS records, decision 0005) and where
        the dataset does not say, 0.5, the trapezoid, for instantaneous rates
        (:func:`odofuse.fusion.joint.prior.with_imu_records`).
    gyro_noise_density_radps_per_sqrt_hz : the gyro's white-noise density when VO is fused
        (rad/s/sqrt(Hz); ``sigma^2 dt``), about the level frame's horizontal axes (roll and
        pitch), and about its vertical where ``gyro_yaw_noise_...`` is None. None (the
        default): the density the dataset states for its gyro records
        (``Sequence.imu_gyro_noise_density_radps_per_sqrt_hz``: a synthetic drive's IMU),
        else 0.001, the per-frame error of KITTI's synced OXTS rates (0.32 mrad a frame;
        decisions 0005, 0035).
    gyro_yaw_noise_density_radps_per_sqrt_hz : the gyro's noise density about the level
        frame's vertical (the yaw) when VO is fused (rad/s/sqrt(Hz));
        ``experiments/gyro_sample_error.py`` measures it on the OXTS drives. None (the
        default): ``gyro_noise_density_radps_per_sqrt_hz``.
    gyro_priors : ``"vo"``: with VO the gyro's noise density and bias prior are this part's;
        ``"imu"``: the same as without VO (``fusion.joint.imu``), the IMU's own grade.
    noise : the covariance of a VO step: ``"calibrated"`` from the vision sigma
        (:func:`odofuse.fusion.vo_frames.vo_noise_imu`, the same for every frame);
        ``"per_frame"``: each pair's PnP covariance (``FusionInputs.vo_cov_prev_curr``)
        times ``noise_scale`` (the calibrated one where a pair has none); ``"moment"``: the
        vision sigma's (6, 6) second moment, cross terms included, where it has one
        (``SensorSigma.moment``, measured against ground truth), else ``"calibrated"``.
    noise_scale : factor (> 0) on the per-frame VO covariance (a variance factor).
    bore_sigma_rad : prior std of each VO boresight angle, the pitch and yaw of VO's
        direction of travel against the IMU's (rad; :mod:`odofuse.fusion.vo_update`); 0
        keeps them at zero.
    bore_rw_rad_per_sqrt_s : their random walk (rad/sqrt(s); ``sigma^2 dt``).
    bore_pitch : estimate the boresight's pitch as well as its yaw (False: yaw only; the
        pitch trades with the mounting pitch ``nhc.*mount_pitch*``).
    scale_sigma : prior std of VO's distance scale-factor error (VO reads ``(1 + s)`` times
        the motion: a baseline or depth bias; :mod:`odofuse.fusion.vo_update`), estimated by
        the models that fuse GPS or a speed sensor (what measures distance; vision+IMU keeps
        VO's scale); 0 keeps it at zero.
    scale_rw_per_sqrt_s : its random walk (1/sqrt(s); ``sigma^2 dt``).
    drift_sigma_rad_per_m : prior std of each axis of VO's rotation drift, the rotation
        error VO makes per metre travelled (rad/m; VO reads ``exp(d |t|)`` more rotation
        than the motion has over a step of ``|t|`` metres: a slow heading drift). Against
        the gyro it is the same difference as a gyro bias, so ``init_gyro_bias_sigma_radps``
        decides which of the two drifts (:mod:`odofuse.fusion.vo_update`, decision 0027); 0
        keeps it at zero.
    drift_rw_rad_per_m_per_sqrt_s : its random walk (rad/m/sqrt(s); ``sigma^2 dt``).
    align_window_s : seconds of VO from the first frame that give the filter its initial
        roll, pitch and velocity (:mod:`odofuse.fusion.vo_alignment`: VO's motion against
        the accelerometer; the heading and position stay the initial state's; decision
        0028); 0 keeps the initial state's.
    align_rollpitch_sigma_rad : the initial roll/pitch std of a state aligned on VO (rad;
        the alignment's error against the truth, decision 0028), in place of
        ``prior.rollpitch_sigma_rad``.
    """

    init_accel_bias_sigma_mps2: float = 0.05
    init_gyro_bias_sigma_radps: float = 0.001
    init_gyro_yaw_bias_sigma_radps: float | None = None
    gyro_end_weight: float | None = None
    gyro_noise_density_radps_per_sqrt_hz: float | None = None
    gyro_yaw_noise_density_radps_per_sqrt_hz: float | None = None
    gyro_priors: Literal["vo", "imu"] = "vo"
    noise: Literal["calibrated", "per_frame", "moment"] = "calibrated"
    noise_scale: float = 1.0
    bore_sigma_rad: float = 0.0
    bore_rw_rad_per_sqrt_s: float = 0.0
    bore_pitch: bool = True
    scale_sigma: float = 0.0
    scale_rw_per_sqrt_s: float = 0.0
    drift_sigma_rad_per_m: float = 0.0
    drift_rw_rad_per_m_per_sqrt_s: float = 0.0
    align_window_s: float = 5.0
    align_rollpitch_sigma_rad: float = 0.005

    def __post_init__(self) -> None:
        _nonneg(self, "vo", "align_window_s", "init_accel_bias_sigma_mps2",
                "init_gyro_bias_sigma_radps", "bore_sigma_rad", "bore_rw_rad_per_sqrt_s",
                "scale_sigma", "scale_rw_per_sqrt_s", "drift_sigma_rad_per_m",
                "drift_rw_rad_per_m_per_sqrt_s")
        check(self, f"{_PREFIX}.vo", gyro_priors=one_of("vo", "imu"),
              noise=one_of("calibrated", "per_frame", "moment"), noise_scale=above(0),
              gyro_yaw_noise_density_radps_per_sqrt_hz=optional(_NONNEG_FINITE),
              gyro_end_weight=optional(_NONNEG_FINITE),
              gyro_noise_density_radps_per_sqrt_hz=optional(_NONNEG_FINITE),
              init_gyro_yaw_bias_sigma_radps=optional(_NONNEG_FINITE),
              align_rollpitch_sigma_rad=above(0))


@dataclass(frozen=True)
class SpeedUpdate:
    """Forward-speed updates (wheel speed, CAN bus) with a scale-factor state
    (``fusion.joint.speed.*``, used when ``speed`` is fused).

    Attributes
    ----------
    sigma_mps : std of one speed sample (m/s, > 0).
    scale_sigma : prior std of the sensor's scale-factor error (a fraction: 0.02 = 2 %).
    scale_rw_per_sqrt_s : random walk of the scale-factor error (1/sqrt(s); ``sigma^2
        dt``).
    """

    sigma_mps: float = 0.1
    scale_sigma: float = 0.02
    scale_rw_per_sqrt_s: float = 1e-5

    def __post_init__(self) -> None:
        check(self, f"{_PREFIX}.speed", sigma_mps=above(0))
        _nonneg(self, "speed", "scale_sigma", "scale_rw_per_sqrt_s")


@dataclass(frozen=True)
class MotionNoise:
    """Process noise beside the IMU's sensor noise (``fusion.joint.motion.*``).

    Attributes
    ----------
    pos_rw_m_per_sqrt_s : random walk of the position beside the IMU's motion (m/sqrt(s);
        ``sigma^2 dt``): what moves the GPS and its reference without the car moving
        (decision 0002); with ``estimate_pos_rw`` the value of the models without GPS.
    estimate_pos_rw : each GPS-fused model takes the random walk that maximises its own GPS
        innovation log-likelihood (:mod:`odofuse.fusion.pos_rw`, decision 0017); the
        pipeline's fusion step runs the search, a direct :func:`run_joint` call uses
        ``pos_rw_m_per_sqrt_s``.
    cv_accel_noise_density_mps2_per_sqrt_hz, cv_gyro_noise_density_radps_per_sqrt_hz :
        noise densities of the IMU-free constant-velocity model (also used over gap-filled
        IMU intervals): the velocity and attitude take ``sigma^2 dt``, the position the
        acceleration's ``(sigma dt^2 / 2)^2``.
    """

    pos_rw_m_per_sqrt_s: float = 0.09
    estimate_pos_rw: bool = True
    cv_accel_noise_density_mps2_per_sqrt_hz: float = 2.0
    cv_gyro_noise_density_radps_per_sqrt_hz: float = 0.2

    def __post_init__(self) -> None:
        _nonneg(self, "motion", "pos_rw_m_per_sqrt_s", "cv_accel_noise_density_mps2_per_sqrt_hz",
                "cv_gyro_noise_density_radps_per_sqrt_hz")


@dataclass(frozen=True)
class InitialPrior:
    """Initial stds of the position, velocity and attitude (``fusion.joint.prior.*``).

    Attributes
    ----------
    pos_sigma_m : initial position std (m); None: ``pos_gps_factor`` times the GPS sigma,
        at least ``pos_floor_m`` (decision 0009).
    pos_gps_factor, pos_floor_m : see ``pos_sigma_m``.
    vel_sigma_mps : initial velocity std (m/s).
    rollpitch_sigma_rad, yaw_sigma_rad : initial attitude stds (rad).
    yaw_from_source, yaw_floor_rad : use the initial state's own heading std
        (``InitialState.yaw_sigma_rad``, from the GPS course or the in-motion alignment), at
        least the floor, instead of ``yaw_sigma_rad`` where it states one.
    no_gps_yaw_sigma_rad : cap on the initial yaw std when GPS is not used.
    """

    pos_sigma_m: float | None = None
    pos_gps_factor: float = 5.0
    pos_floor_m: float = 1.0
    vel_sigma_mps: float = 1.0
    rollpitch_sigma_rad: float = 0.03
    yaw_sigma_rad: float = 0.1
    yaw_from_source: bool = True
    yaw_floor_rad: float = 0.01
    no_gps_yaw_sigma_rad: float = 1e-3

    def __post_init__(self) -> None:
        check(self, f"{_PREFIX}.prior", pos_sigma_m=optional(_NONNEG_FINITE))
        _nonneg(self, "prior", "pos_gps_factor", "pos_floor_m", "vel_sigma_mps",
                "rollpitch_sigma_rad", "yaw_sigma_rad", "yaw_floor_rad", "no_gps_yaw_sigma_rad")


@dataclass(frozen=True)
class Nhc:
    """Non-holonomic constraint and the mounting angles it observes (``fusion.joint.nhc.*``,
    decision 0003).

    Attributes
    ----------
    enabled : apply the constraint on the vehicle-frame lateral (and vertical) velocity.
    lateral_sigma_mps : std of the zero-lateral-velocity pseudo-measurement (m/s).
    vertical_sigma_mps : std of the zero-vertical-velocity one (m/s); None: no vertical
        constraint.
    init_mount_pitch_sigma_rad, init_mount_yaw_sigma_rad : prior stds of the two mounting
        angles (rad); 0 keeps that angle at zero.
    mount_rw_rad_per_sqrt_s : random walk of each mounting angle (rad/sqrt(s); ``sigma^2
        dt``).
    """

    enabled: bool = True
    lateral_sigma_mps: float = 0.2
    vertical_sigma_mps: float | None = 0.05
    init_mount_pitch_sigma_rad: float = 0.02
    init_mount_yaw_sigma_rad: float = 0.0
    mount_rw_rad_per_sqrt_s: float = 1e-5

    def __post_init__(self) -> None:
        check(self, f"{_PREFIX}.nhc", vertical_sigma_mps=optional(_NONNEG_FINITE))
        _nonneg(self, "nhc", "lateral_sigma_mps", "init_mount_pitch_sigma_rad",
                "init_mount_yaw_sigma_rad", "mount_rw_rad_per_sqrt_s")


@dataclass(frozen=True)
class Zupt:
    """Zero-velocity updates (``fusion.joint.zupt.*``).

    A sample is stationary when ``|gyro| < max_gyro_radps``, ``| |f| - g | <
    max_accel_mps2``, the horizontal acceleration in the level frame ``|(R (f - b_a))_xy|``
    is below ``max_accel_mps2`` too (``|f|`` alone misses a gentle start), and the filter's
    speed is below ``max_speed_mps``.

    Attributes
    ----------
    enabled : apply zero-velocity updates. sigma_mps : their std per axis (m/s).
    max_gyro_radps, max_accel_mps2, max_speed_mps : the stationarity thresholds.
    """

    enabled: bool = True
    sigma_mps: float = 0.02
    max_gyro_radps: float = 0.01
    max_accel_mps2: float = 0.1
    max_speed_mps: float = 0.5

    def __post_init__(self) -> None:
        _nonneg(self, "zupt", "sigma_mps", "max_gyro_radps", "max_accel_mps2", "max_speed_mps")


@dataclass(frozen=True)
class BiasFault:
    """The IMU bias fault test on the GPS innovations and the covariance re-opening it and
    gate recovery apply (``fusion.joint.bias_fault.*``, decision 0004).

    Attributes
    ----------
    window : the test sums the last ``window`` accepted whitened GPS innovations; 0 turns
        it off.
    prob : the chi-square (3 dof) quantile above which a fault is declared, in (0, 1).
    recovery_accel_bias_sigma_mps2, recovery_gyro_bias_sigma_radps,
    recovery_attitude_sigma_rad, recovery_velocity_sigma_mps : the stds the covariance is
        re-opened to on a detected fault and at a gate recovery.
    """

    window: int = 50
    prob: float = 0.9999
    recovery_accel_bias_sigma_mps2: float = 0.1
    recovery_gyro_bias_sigma_radps: float = 0.005
    recovery_attitude_sigma_rad: float = 0.01
    recovery_velocity_sigma_mps: float = 0.0

    def __post_init__(self) -> None:
        check(self, f"{_PREFIX}.bias_fault", window=_NONNEG,
              prob=between(0, 1, open_lo=True, open_hi=True))
        _nonneg(self, "bias_fault", "recovery_accel_bias_sigma_mps2",
                "recovery_gyro_bias_sigma_radps", "recovery_attitude_sigma_rad",
                "recovery_velocity_sigma_mps")


@dataclass(frozen=True)
class Smoother:
    """The Rauch-Tung-Striebel pass over the filtered track (``fusion.joint.smoother.*``).

    Attributes
    ----------
    enabled : output the smoothed track (the causal one stays in ``info``).
    without_gps : smooth runs without GPS too.
    fixed_point : a model without GPS writes its causal track relative to its anchor pose
        (its first, or the first whose record was not filled in) as a fixed-point smoother
        estimates that pose from every measurement so far
        (:mod:`odofuse.fusion.fixed_point`, decision 0029); False: relative to the anchor
        as it was estimated at the anchor frame.
    fixed_point_window_s : seconds after the anchor over which the fixed-point smoother
        corrects it (> 0); later frames leave its estimate as it is then. None: every frame.
    """

    enabled: bool = True
    without_gps: bool = True
    fixed_point: bool = True
    fixed_point_window_s: float | None = 10.0

    def __post_init__(self) -> None:
        check(self, f"{_PREFIX}.smoother", fixed_point_window_s=optional(
            all_of(finite(), above(0))))


@dataclass(frozen=True)
class JointParams:
    """Settings of the joint ESKF (``fusion.joint.*``), one part per mechanism (module
    docstring; ``docs/joint_filter.md`` describes the filter)."""

    imu: ImuNoise = field(default_factory=ImuNoise)
    gps: GpsUpdate = field(default_factory=GpsUpdate)
    vo: VoUpdate = field(default_factory=VoUpdate)
    speed: SpeedUpdate = field(default_factory=SpeedUpdate)
    motion: MotionNoise = field(default_factory=MotionNoise)
    prior: InitialPrior = field(default_factory=InitialPrior)
    nhc: Nhc = field(default_factory=Nhc)
    zupt: Zupt = field(default_factory=Zupt)
    bias_fault: BiasFault = field(default_factory=BiasFault)
    smoother: Smoother = field(default_factory=Smoother)

    def __post_init__(self) -> None:
        for name, part_cls in _part_types().items():
            part = getattr(self, name)
            require(isinstance(part, part_cls),
                    f"{_PREFIX}.{name}: must be a {part_cls.__name__}, got "
                    f"{type(part).__name__}")


@functools.cache
def _part_types() -> dict[str, type]:
    """Each part of :class:`JointParams` and its settings class (from the annotations)."""
    return typing.get_type_hints(JointParams)
