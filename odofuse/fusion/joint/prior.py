"""What the joint filter hands its state: the noise figures for the sensor set
(:func:`eskf_params`), the initial error stds (:func:`initial_sigmas`) and, with VO, the
gyro bias's initial covariance with its own figure about the vertical
(:func:`gyro_bias_cov`)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from odofuse.core.imu.state import ImuBias
from odofuse.core.noise import IMU_GRADES, ImuGrade
from odofuse.core.strapdown import record_end_weight
from odofuse.errors import ConfigError
from odofuse.fusion.eskf import EskfParams
from odofuse.fusion.joint.settings import JointParams

__all__ = ["KITTI_SYNCED_GYRO_DENSITY_RADPS_PER_SQRT_HZ", "eskf_params",
           "grade_gyro_bias_sigma_radps", "gyro_bias_cov", "initial_sigmas",
           "vo_gyro_end_weight", "vo_gyro_noise_density", "with_gyro_priors",
           "with_imu_grade", "with_imu_records"]

KITTI_SYNCED_GYRO_DENSITY_RADPS_PER_SQRT_HZ = 0.001
"""The gyro's noise density with VO where the dataset states none: the per-frame error of
KITTI's synced OXTS rates with the end sample, 0.32 mrad a frame (decision 0005), far above
the RT3003's angle random walk (5.8e-5 rad/sqrt(s)): the error of its sampling."""

END_WEIGHT_FOR_RATES = {"interval_mean": 1.0, "instantaneous": 0.5}
"""The gyro's end-sample weight with VO for each kind of recorded rate
(``Sequence.imu_rates``): the end sample is an interval mean's rotation, the trapezoid an
instantaneous rate's."""


def vo_gyro_end_weight(params: JointParams) -> float:
    """The gyro's end-sample weight with VO: ``vo.gyro_end_weight``, or 1.0 (interval means)
    where neither the run nor the dataset set it (:func:`with_imu_records`)."""
    w = params.vo.gyro_end_weight
    return END_WEIGHT_FOR_RATES["interval_mean"] if w is None else float(w)


def vo_gyro_noise_density(params: JointParams) -> float:
    """The gyro's noise density with VO (rad/s/sqrt(Hz)):
    ``vo.gyro_noise_density_radps_per_sqrt_hz``, or
    :data:`KITTI_SYNCED_GYRO_DENSITY_RADPS_PER_SQRT_HZ` where neither the run nor the
    dataset set it (:func:`with_imu_records`)."""
    d = params.vo.gyro_noise_density_radps_per_sqrt_hz
    return KITTI_SYNCED_GYRO_DENSITY_RADPS_PER_SQRT_HZ if d is None else float(d)


def with_imu_records(params: JointParams, rates: str | None,
                     gyro_density_radps_per_sqrt_hz: float | None) -> JointParams:
    """``params`` with the gyro model with VO of the dataset's records (decision 0035):
    where ``vo.gyro_end_weight`` is None, the end sample for interval-mean ``rates`` and
    the trapezoid for instantaneous ones (``Sequence.imu_rates``); where
    ``vo.gyro_noise_density_radps_per_sqrt_hz`` is None, the records' stated density
    (``Sequence.imu_gyro_noise_density_radps_per_sqrt_hz``). A figure the run sets, and
    one the dataset does not state, are left as they are.

    Raises
    ------
    ConfigError
        ``rates`` is neither None nor a kind of :data:`END_WEIGHT_FOR_RATES`.
    """
    if rates is not None and rates not in END_WEIGHT_FOR_RATES:
        raise ConfigError(f"imu_rates: {rates!r} is not one of "
                          + ", ".join(END_WEIGHT_FOR_RATES))
    vo = params.vo
    weight, density = vo.gyro_end_weight, vo.gyro_noise_density_radps_per_sqrt_hz
    if weight is None and rates is not None:
        weight = END_WEIGHT_FOR_RATES[rates]
    if density is None and gyro_density_radps_per_sqrt_hz is not None:
        density = float(gyro_density_radps_per_sqrt_hz)
    if (weight, density) == (vo.gyro_end_weight, vo.gyro_noise_density_radps_per_sqrt_hz):
        return params
    return dataclasses.replace(params, vo=dataclasses.replace(
        vo, gyro_end_weight=weight, gyro_noise_density_radps_per_sqrt_hz=density))


def with_gyro_priors(params: JointParams) -> JointParams:
    """``params`` with the VO gyro settings of ``params.vo.gyro_priors`` (``"imu"``: the
    gyro noise density and bias prior without VO, ``params.imu``'s)."""
    if params.vo.gyro_priors == "vo":
        return params
    vo = dataclasses.replace(
        params.vo,
        gyro_noise_density_radps_per_sqrt_hz=params.imu.gyro_noise_density_radps_per_sqrt_hz,
        gyro_yaw_noise_density_radps_per_sqrt_hz=None,
        init_gyro_bias_sigma_radps=params.imu.init_gyro_bias_sigma_radps,
        init_gyro_yaw_bias_sigma_radps=None)
    return dataclasses.replace(params, vo=vo)


def grade_gyro_bias_sigma_radps(grade: ImuGrade) -> float:
    """The 1-sigma gyro bias (rad/s) a filter starts from on an IMU of ``grade``: its
    turn-on residual and in-run bias instability together, ``hypot(turn_on, instability)``
    (KITTI's OXTS RT3003: 2 deg/h, 9.7e-6 rad/s)."""
    return float(np.hypot(grade.gyro_turn_on_bias_radps, grade.gyro_bias_instability_radps))


def with_imu_grade(params: JointParams, imu_grade: str | None) -> JointParams:
    """``params`` with the gyro's yaw bias prior of an IMU of ``imu_grade`` (a name of
    :data:`odofuse.core.noise.IMU_GRADES`) where ``vo.init_gyro_yaw_bias_sigma_radps`` is
    None (decision 0031); ``params`` as they are where it is set, or without a grade.

    Raises
    ------
    ConfigError
        ``imu_grade`` is not a grade.
    """
    if imu_grade is None:
        return params
    if imu_grade not in IMU_GRADES:
        raise ConfigError(f"imu_grade: {imu_grade!r} is not one of " + ", ".join(IMU_GRADES))
    if params.vo.init_gyro_yaw_bias_sigma_radps is not None:
        return params
    sigma = grade_gyro_bias_sigma_radps(IMU_GRADES[imu_grade])
    return dataclasses.replace(params, vo=dataclasses.replace(
        params.vo, init_gyro_yaw_bias_sigma_radps=sigma))


def eskf_params(params: JointParams, use_vo: bool, measures_distance: bool = False,
                records_per_sample: int = 1) -> EskfParams:
    """The state's noise figures and constraint sigmas from ``params``: with VO the gyro's
    end-sample weight and noise density are ``params.vo``'s (its per-frame error is weighed
    against VO's rotation). VO's scale state (``vo.scale_sigma``) only where the model fuses
    a sensor that ``measures_distance`` (GPS, a speed sensor); without one only the
    accelerometer sees VO's scale, and the state there mostly takes up other errors.

    The gyro's end-sample weight ``w`` is one logged record's: a sample whose rates are the
    mean of ``records_per_sample`` = n records (:class:`~odofuse.core.types.ImuSamples`)
    gets :func:`~odofuse.core.strapdown.record_end_weight`, ``1 - (1 - w) / n``, which keeps
    the lag of the record-level rule, ``(1 - w)`` records, the same in seconds (1.0, VO's,
    stays the end sample)."""
    imu, motion, nhc = params.imu, params.motion, params.nhc
    w_gyro = record_end_weight(vo_gyro_end_weight(params) if use_vo else imu.gyro_end_weight,
                               records_per_sample)
    return EskfParams(
        gravity_mps2=imu.gravity_mps2,
        accel_noise_density_mps2_per_sqrt_hz=imu.accel_noise_density_mps2_per_sqrt_hz,
        gyro_noise_density_radps_per_sqrt_hz=(
            vo_gyro_noise_density(params) if use_vo
            else imu.gyro_noise_density_radps_per_sqrt_hz),
        accel_bias_rw_mps2_per_sqrt_s=imu.accel_bias_rw_mps2_per_sqrt_s,
        gyro_bias_rw_radps_per_sqrt_s=imu.gyro_bias_rw_radps_per_sqrt_s,
        pos_rw_m_per_sqrt_s=motion.pos_rw_m_per_sqrt_s,
        mount_rw_rad_per_sqrt_s=nhc.mount_rw_rad_per_sqrt_s,
        gyro_yaw_noise_density_radps_per_sqrt_hz=(
            params.vo.gyro_yaw_noise_density_radps_per_sqrt_hz if use_vo else None),
        gyro_end_weight=w_gyro,
        accel_end_weight=imu.accel_end_weight,
        cv_accel_noise_density_mps2_per_sqrt_hz=motion.cv_accel_noise_density_mps2_per_sqrt_hz,
        cv_gyro_noise_density_radps_per_sqrt_hz=motion.cv_gyro_noise_density_radps_per_sqrt_hz,
        nhc_lateral_sigma_mps=nhc.lateral_sigma_mps,
        nhc_vertical_sigma_mps=nhc.vertical_sigma_mps,
        zupt_sigma_mps=params.zupt.sigma_mps, speed_scale_sigma=params.speed.scale_sigma,
        speed_scale_rw_per_sqrt_s=params.speed.scale_rw_per_sqrt_s,
        vo_bore_sigma_rad=params.vo.bore_sigma_rad,
        vo_bore_rw_rad_per_sqrt_s=params.vo.bore_rw_rad_per_sqrt_s,
        vo_bore_pitch=params.vo.bore_pitch,
        vo_scale_sigma=params.vo.scale_sigma if measures_distance else 0.0,
        vo_scale_rw_per_sqrt_s=params.vo.scale_rw_per_sqrt_s if measures_distance else 0.0,
        vo_drift_sigma_rad_per_m=params.vo.drift_sigma_rad_per_m,
        vo_drift_rw_rad_per_m_per_sqrt_s=params.vo.drift_rw_rad_per_m_per_sqrt_s)


def initial_sigmas(init: Any, params: JointParams, gps_sigma_m: float | None,
                   use_vo: bool, imu_bias: ImuBias | None = None) -> np.ndarray:
    """(17,) initial error stds ``[dp, dv, dtheta, dba, dbg, dmount]`` of the filter.

    ``imu_bias`` (or None): a bias measured at rest is known to the std
    of its mean (``accel_sigma_mps2``, ``gyro_sigma_radps``), which floors the bias stds (a
    rest bias is no more exact than the samples it averaged)."""
    prior = params.prior
    pos0 = prior.pos_sigma_m
    if pos0 is None:
        # The initial position is a fit over the first fixes (or the origin): it is not one
        # fix, and a prior as tight as a cm-level GPS would gate out every fix once the fit
        # is off. With GPS it is a fit over the very fixes the filter then uses: a prior as
        # tight as one fix counts them twice (pos_gps_factor widens it).
        pos0 = max(prior.pos_gps_factor * gps_sigma_m if gps_sigma_m is not None
                   else 0.0, prior.pos_floor_m)
    rp, yaw = prior.rollpitch_sigma_rad, prior.yaw_sigma_rad
    rp_src = getattr(init, "rollpitch_sigma_rad", None)
    if rp_src is not None:
        # the roll/pitch std the initial state's maker states (the VO alignment's)
        rp = float(rp_src)
    yaw_src = getattr(init, "yaw_sigma_rad", None)
    if prior.yaw_from_source and yaw_src is not None:
        # the initial state's own heading std (GPS course / in-motion alignment)
        yaw = max(float(yaw_src), prior.yaw_floor_rad)
    if gps_sigma_m is None:
        # Without an absolute sensor the heading is unobservable: the initial heading
        # defines the output frame. A wide prior would only let linearisation errors of
        # the VO updates rotate it (the known EKF-VIO inconsistency).
        yaw = min(yaw, prior.no_gps_yaw_sigma_rad)
    ba0, bg0 = _bias_sigmas(params, use_vo, imu_bias)
    return np.concatenate([np.full(3, pos0), np.full(3, prior.vel_sigma_mps),
                           [rp, rp, yaw], np.full(3, ba0), np.full(3, bg0),
                           [params.nhc.init_mount_pitch_sigma_rad,
                            params.nhc.init_mount_yaw_sigma_rad]])


def _bias_sigmas(params: JointParams, use_vo: bool, imu_bias: ImuBias | None,
                 gyro_radps: float | None = None) -> tuple[float, float]:
    """The initial accelerometer and gyro bias stds (m/s^2, rad/s): the IMU's, with VO at
    least ``params.vo``'s (``gyro_radps`` in place of its gyro figure where given), each at
    least the rest measurement's std."""
    ba0, bg0 = params.imu.init_accel_bias_sigma_mps2, params.imu.init_gyro_bias_sigma_radps
    if use_vo:
        # VO's relative poses make both biases observable within seconds (VIO).
        ba0 = max(ba0, params.vo.init_accel_bias_sigma_mps2)
        bg0 = max(bg0, params.vo.init_gyro_bias_sigma_radps if gyro_radps is None
                  else gyro_radps)
    if imu_bias is not None:
        ba0 = max(ba0, imu_bias.accel_sigma_mps2)
        bg0 = max(bg0, imu_bias.gyro_sigma_radps)
    return ba0, bg0


def gyro_bias_cov(init: Any, params: JointParams, use_vo: bool,
                  imu_bias: ImuBias | None = None) -> np.ndarray | None:
    """(3, 3) initial covariance of the gyro bias (IMU frame, (rad/s)^2) where its std
    about the level frame's vertical differs from the horizontal one, else None (the
    diagonal of :func:`initial_sigmas` holds).

    With VO and ``params.vo.init_gyro_yaw_bias_sigma_radps`` set, the bias std is
    :func:`initial_sigmas`' about the level frame's horizontal axes and that figure about
    its vertical (each floored by the rest measurement's std, as there), turned into the
    IMU frame by the initial attitude ``init.R_level_imu``: ``R^T diag(h^2, h^2, v^2) R``.
    """
    yaw = params.vo.init_gyro_yaw_bias_sigma_radps
    if not use_vo or yaw is None:
        return None
    horizontal = _bias_sigmas(params, use_vo, imu_bias)[1]
    vertical = _bias_sigmas(params, use_vo, imu_bias, gyro_radps=float(yaw))[1]
    R = np.asarray(init.R_level_imu, float)
    return R.T @ np.diag([horizontal**2, horizontal**2, vertical**2]) @ R
