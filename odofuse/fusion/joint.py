"""odofuse's default estimator: one joint error-state Kalman filter (ESKF).

A 17-state ESKF (position, velocity, attitude, two IMU biases, two mounting angles; the
state and its propagation live in :mod:`odofuse.fusion.eskf`) is driven by the IMU
(trapezoid over the samples bounding each frame interval; constant velocity without an
IMU or over gap-filled records), updated by VO relative poses (stochastic cloning of the
previous pose), by GPS positions behind a chi-square innovation gate with gate recovery,
by non-holonomic constraints, by zero-velocity updates and, with a speed sensor, by the
forward speed (with its scale factor as one more state), and smoothed by a
Rauch-Tung-Striebel pass (:func:`odofuse.fusion.smoother.rts_smoother`; the forward,
causal track stays in ``info["T_level_imu_filtered"]``). ``docs/joint_filter.md`` gives
the design reasons, ``docs/decisions/`` the measured choices behind the defaults.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np

from odofuse.core.geometry import make_T
from odofuse.core.noise import chi2_quantile
from odofuse.core.timing import associate
from odofuse.core.types import Trajectory
from odofuse.errors import FusionError
from odofuse.fusion.cross_covariance import (
    filtered_cross_covariance,
    smoothed_cross_covariance,
)
from odofuse.fusion.eskf import (
    ACC_BIAS,
    ATT,
    GYRO_BIAS,
    POS,
    VEL,
    EskfParams,
    EskfState,
    boxminus,
    boxplus,
)
from odofuse.fusion.inputs import (
    FusionInputs,
    FusionResult,
    align_gps,
    align_gps_cov,
    align_speed,
    gapfilled_imu_samples,
    vo_noise_imu,
)
from odofuse.fusion.smoother import rts_smoother

_POS_ATT = np.ix_(*2 * (np.r_[POS.start:POS.stop, ATT.start:ATT.stop],))
"""Index of the (6, 6) ``[position, attitude]`` block of the error covariance."""

__all__ = ["JointParams", "JointFilter", "JointEpoch", "eskf_params", "filter_for",
           "run_joint"]


@dataclass(frozen=True)
class JointParams:
    """Settings of the joint ESKF (units in the names; noise densities per sqrt(s)).

    The filter is described in ``docs/joint_filter.md``; the measured choices behind the
    defaults are decision records in ``docs/decisions/`` (numbers below in brackets).

    Attributes
    ----------
    gravity_mps2 : magnitude of gravity (level frame, -z).
    accel_noise_mps2, gyro_noise_radps : white noise of the IMU samples
        (``Q = sigma^2 dt``) [0006].
    accel_bias_rw_mps2, gyro_bias_rw_radps : bias random walks.
    init_accel_bias_sigma_mps2, init_gyro_bias_sigma_radps : initial bias stds without VO;
        0 keeps the biases fixed, as suits a bias-compensated IMU such as KITTI's OXTS
        (give non-zero stds for a raw IMU) [0004].
    vo_accel_bias_sigma_mps2, vo_gyro_bias_sigma_radps : initial bias stds (at least) when
        VO is fused, whose relative poses make the biases observable; 0 keeps them fixed.
    pos_rw_mps : random walk of the position beside the IMU's motion: what moves the GPS
        and its reference without the car moving [0002].
    init_pos_sigma_m, init_pos_gps_factor, init_pos_floor_m : initial position std; None
        uses the factor times the GPS sigma, at least the floor [0009].
    init_vel_sigma_mps, init_rollpitch_sigma_rad, init_yaw_sigma_rad : initial stds.
    init_yaw_from_source, init_yaw_floor_rad : use the initial state's own heading std
        (``InitialState.yaw_sigma_rad``, from the GPS course or the in-motion alignment),
        at least the floor, instead of ``init_yaw_sigma_rad`` where it states one.
    no_gps_yaw_sigma_rad : cap on the initial yaw std when GPS is not used.
    nhc, nhc_lateral_sigma_mps, nhc_vertical_sigma_mps : non-holonomic constraint on the
        vehicle-frame lateral (and, when its sigma is not None, vertical) velocity [0003].
    init_mount_pitch_sigma_rad, init_mount_yaw_sigma_rad, mount_rw_rad : prior stds and
        random walk (per sqrt(s)) of the two mounting angles; a zero prior std keeps that
        angle at zero [0003].
    zupt, zupt_sigma_mps, zupt_gyro_radps, zupt_accel_mps2, zupt_max_speed_mps :
        zero-velocity updates when ``|gyro| < zupt_gyro_radps``, ``| |f| - g | <
        zupt_accel_mps2``, the horizontal acceleration in the level frame
        ``|(R (f - b_a))_xy|`` is below ``zupt_accel_mps2`` too (``|f|`` alone misses a
        gentle start), and the filter's speed is below ``zupt_max_speed_mps``.
    gyro_end_weight, accel_end_weight : weight of the sample at the end of a frame interval
        (0.5 = trapezoid, 1.0 = end sample) without VO [0005].
    vo_gyro_end_weight, vo_gyro_noise_radps : the gyro's end-sample weight and white noise
        when VO is fused [0005].
    vo_gyro_priors : ``"vo"`` (default): with VO the gyro's white noise is
        ``vo_gyro_noise_radps`` and its bias prior at least ``vo_gyro_bias_sigma_radps``;
        ``"imu"``: the same as without VO (``gyro_noise_radps``,
        ``init_gyro_bias_sigma_radps``), the IMU's own grade.
    vo_noise : the covariance of a VO step: ``"calibrated"`` (default) from the vision
        sigma (:func:`odofuse.fusion.inputs.vo_noise_imu`, the same for every frame);
        ``"per_frame"``: each pair's PnP covariance (``FusionInputs.vo_cov_prev_curr``,
        cross terms included, :func:`odofuse.fusion.inputs.vo_cov_in_imu`) times
        ``vo_noise_scale`` (the calibrated one where a pair has none).
    vo_noise_scale : factor (> 0) on the per-frame VO covariance (a variance factor).
    gps_gate_prob : chi-square gate probability (3 dof); 1.0 disables gating.
    gps_max_rejects : consecutive rejections after which the filter re-converges (gate
        recovery) [0009].
    gps_vertical_factor : vertical GPS sigma = factor * horizontal sigma.
    recovery_accel_bias_sigma_mps2, recovery_gyro_bias_sigma_radps,
    recovery_attitude_sigma_rad, recovery_velocity_sigma_mps : the stds the filter re-opens
        the covariance to on a detected IMU bias fault and at a gate recovery [0004].
    bias_fault_window, bias_fault_prob : the bias fault test on the last
        ``bias_fault_window`` accepted GPS innovations (``JointFilter._bias_fault_check``;
        0 turns it off) [0004].
    cv_accel_sigma_mps2, cv_gyro_sigma_radps : process noise of the IMU-free model (also
        used over gap-filled IMU intervals).
    skip_gapfilled_imu, skip_gapfilled_gps : ignore gap-filled inertial records and the
        GPS fixes stamped on them [0012].
    smoother, smooth_without_gps : output the RTS-smoothed track (with GPS; and without
        GPS unless ``smooth_without_gps`` is False).
    speed_sigma_mps : std of one forward-speed sample (wheel speed, CAN bus; m/s), used
        when ``speed`` is fused.
    speed_scale_sigma, speed_scale_rw_per_sqrt_s : prior std and random walk of the speed
        sensor's scale-factor error (a fraction: 0.02 = 2 %).
    """

    gravity_mps2: float = 9.81
    accel_noise_mps2: float = 0.05
    gyro_noise_radps: float = 0.0003
    accel_bias_rw_mps2: float = 0.0
    pos_rw_mps: float = 0.09
    gyro_bias_rw_radps: float = 0.0
    init_pos_sigma_m: float | None = None
    init_pos_floor_m: float = 1.0
    init_pos_gps_factor: float = 5.0
    init_vel_sigma_mps: float = 1.0
    init_rollpitch_sigma_rad: float = 0.03
    init_yaw_sigma_rad: float = 0.1
    init_yaw_from_source: bool = True
    init_yaw_floor_rad: float = 0.01
    no_gps_yaw_sigma_rad: float = 1e-3
    init_accel_bias_sigma_mps2: float = 0.0
    init_gyro_bias_sigma_radps: float = 0.0
    vo_accel_bias_sigma_mps2: float = 0.05
    vo_gyro_bias_sigma_radps: float = 0.001
    nhc: bool = True
    nhc_lateral_sigma_mps: float = 0.2
    nhc_vertical_sigma_mps: float | None = 0.05
    init_mount_pitch_sigma_rad: float = 0.02
    init_mount_yaw_sigma_rad: float = 0.0
    mount_rw_rad: float = 1e-5
    zupt: bool = True
    zupt_sigma_mps: float = 0.02
    zupt_gyro_radps: float = 0.01
    zupt_accel_mps2: float = 0.1
    zupt_max_speed_mps: float = 0.5
    gyro_end_weight: float = 0.5
    accel_end_weight: float = 0.5
    vo_gyro_end_weight: float = 1.0
    vo_gyro_noise_radps: float = 0.001
    vo_gyro_priors: Literal["vo", "imu"] = "vo"
    vo_noise: Literal["calibrated", "per_frame"] = "calibrated"
    vo_noise_scale: float = 1.0
    gps_gate_prob: float = 0.9999
    gps_max_rejects: int = 10
    gps_vertical_factor: float = 1.5
    recovery_accel_bias_sigma_mps2: float = 0.1
    recovery_gyro_bias_sigma_radps: float = 0.005
    bias_fault_window: int = 50
    recovery_attitude_sigma_rad: float = 0.01
    recovery_velocity_sigma_mps: float = 0.0
    bias_fault_prob: float = 0.9999
    cv_accel_sigma_mps2: float = 2.0
    cv_gyro_sigma_radps: float = 0.2
    skip_gapfilled_imu: bool = True
    skip_gapfilled_gps: bool = True
    smoother: bool = True
    smooth_without_gps: bool = True
    speed_sigma_mps: float = 0.1
    speed_scale_sigma: float = 0.02
    speed_scale_rw_per_sqrt_s: float = 1e-5

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if isinstance(value, float) and not (np.isfinite(value) and value >= 0):
                raise FusionError(f"JointParams.{name}: must be finite and >= 0, got {value}")
        if self.bias_fault_window < 0 or not 0.0 < self.bias_fault_prob < 1.0:
            raise FusionError(f"JointParams.bias_fault_window / bias_fault_prob: need >= 0 and "
                              f"(0, 1), got {self.bias_fault_window}, {self.bias_fault_prob}")
        if not self.speed_sigma_mps > 0:
            raise FusionError(f"JointParams.speed_sigma_mps: must be > 0, got "
                              f"{self.speed_sigma_mps}")
        if self.vo_gyro_priors not in ("vo", "imu"):
            raise FusionError(f"JointParams.vo_gyro_priors: {self.vo_gyro_priors!r} is not "
                              "'vo' or 'imu'")
        if self.vo_noise not in ("calibrated", "per_frame"):
            raise FusionError(f"JointParams.vo_noise: {self.vo_noise!r} is not 'calibrated' "
                              "or 'per_frame'")
        if not self.vo_noise_scale > 0:
            raise FusionError(f"JointParams.vo_noise_scale: must be > 0, got "
                              f"{self.vo_noise_scale}")
        if not 0.0 < self.gps_gate_prob <= 1.0:
            raise FusionError(f"JointParams.gps_gate_prob: must be in (0, 1], got "
                              f"{self.gps_gate_prob}")


def _with_gyro_priors(params: JointParams) -> JointParams:
    """``params`` with the VO gyro settings of ``params.vo_gyro_priors`` (``"imu"``: the
    gyro noise and bias prior without VO)."""
    if params.vo_gyro_priors == "vo":
        return params
    return dataclasses.replace(params, vo_gyro_noise_radps=params.gyro_noise_radps,
                               vo_gyro_bias_sigma_radps=params.init_gyro_bias_sigma_radps)


def eskf_params(params: JointParams, use_vo: bool) -> EskfParams:
    """The state's noise figures and constraint sigmas from ``params``: with VO the gyro's
    end-sample weight and white noise are ``vo_gyro_end_weight``, ``vo_gyro_noise_radps``
    (its per-frame error is weighed against VO's rotation)."""
    return EskfParams(
        gravity_mps2=params.gravity_mps2, accel_noise_mps2=params.accel_noise_mps2,
        gyro_noise_radps=params.vo_gyro_noise_radps if use_vo else params.gyro_noise_radps,
        accel_bias_rw_mps2=params.accel_bias_rw_mps2,
        gyro_bias_rw_radps=params.gyro_bias_rw_radps, pos_rw_mps=params.pos_rw_mps,
        mount_rw_rad=params.mount_rw_rad,
        gyro_end_weight=params.vo_gyro_end_weight if use_vo else params.gyro_end_weight,
        accel_end_weight=params.accel_end_weight,
        cv_accel_sigma_mps2=params.cv_accel_sigma_mps2,
        cv_gyro_sigma_radps=params.cv_gyro_sigma_radps,
        nhc_lateral_sigma_mps=params.nhc_lateral_sigma_mps,
        nhc_vertical_sigma_mps=params.nhc_vertical_sigma_mps,
        zupt_sigma_mps=params.zupt_sigma_mps, speed_scale_sigma=params.speed_scale_sigma,
        speed_scale_rw_per_sqrt_s=params.speed_scale_rw_per_sqrt_s)


def _initial_sigmas(init: Any, params: JointParams, gps_sigma_m: float | None,
                    use_vo: bool) -> np.ndarray:
    """(17,) initial error stds ``[dp, dv, dtheta, dba, dbg, dmount]`` of the filter."""
    pos0 = params.init_pos_sigma_m
    if pos0 is None:
        # The initial position is a fit over the first fixes (or the origin): it is not one
        # fix, and a prior as tight as a cm-level GPS would gate out every fix once the fit
        # is off. With GPS it is a fit over the very fixes the filter then uses: a prior as
        # tight as one fix counts them twice (init_pos_gps_factor widens it).
        pos0 = max(params.init_pos_gps_factor * gps_sigma_m if gps_sigma_m is not None
                   else 0.0, params.init_pos_floor_m)
    rp, yaw = params.init_rollpitch_sigma_rad, params.init_yaw_sigma_rad
    yaw_src = getattr(init, "yaw_sigma_rad", None)
    if params.init_yaw_from_source and yaw_src is not None:
        # the initial state's own heading std (GPS course / in-motion alignment)
        yaw = max(float(yaw_src), params.init_yaw_floor_rad)
    if gps_sigma_m is None:
        # Without an absolute sensor the heading is unobservable: the initial heading
        # defines the output frame. A wide prior would only let linearisation errors of
        # the VO updates rotate it (the known EKF-VIO inconsistency).
        yaw = min(yaw, params.no_gps_yaw_sigma_rad)
    ba0, bg0 = params.init_accel_bias_sigma_mps2, params.init_gyro_bias_sigma_radps
    if use_vo:
        # VO's relative poses make both biases observable within seconds (VIO).
        ba0 = max(ba0, params.vo_accel_bias_sigma_mps2)
        bg0 = max(bg0, params.vo_gyro_bias_sigma_radps)
    return np.concatenate([np.full(3, pos0), np.full(3, params.init_vel_sigma_mps),
                           [rp, rp, yaw], np.full(3, ba0), np.full(3, bg0),
                           [params.init_mount_pitch_sigma_rad,
                            params.init_mount_yaw_sigma_rad]])


def _stamped(t_s: np.ndarray, t_fix_s: np.ndarray, tol_s: float = 1e-3) -> np.ndarray:
    """(N,) bool: frames ``t_s`` that carry a fix stamped within ``tol_s`` of the frame
    (:func:`odofuse.core.timing.associate`)."""
    out = np.zeros(len(t_s), bool)
    i_frame, _ = associate(np.asarray(t_s, float), np.sort(np.asarray(t_fix_s, float)), tol_s)
    out[i_frame] = True
    return out


def _stationary(f: np.ndarray, w: np.ndarray, R_level_imu: np.ndarray, ba: np.ndarray,
                speed_mps: float, params: JointParams) -> bool:
    """Zero-velocity test of one sample (see ``JointParams.zupt*``).

    Parameters
    ----------
    f : (3,) specific force (IMU frame, m/s^2). w : (3,) rate (rad/s).
    R_level_imu : (3, 3) the filter's attitude. ba : (3,) accelerometer bias (m/s^2).
    speed_mps : the filter's speed.
    """
    if not (speed_mps < params.zupt_max_speed_mps and np.linalg.norm(w) < params.zupt_gyro_radps
            and abs(np.linalg.norm(f) - params.gravity_mps2) < params.zupt_accel_mps2):
        return False
    a_xy = (R_level_imu @ (f - ba))[:2]
    return bool(np.hypot(a_xy[0], a_xy[1]) < params.zupt_accel_mps2)


def _positive_sigma(sigma: Any, sensor: str, attr: str, what: str, who: str) -> float:
    value = getattr(sigma, attr, None)
    if value is None or not np.isfinite(value) or value <= 0:
        raise FusionError(f"{who}: sigmas[{sensor!r}].{attr} must be > 0 for {what}, "
                          f"got {value}")
    return float(value)


@dataclass(frozen=True)
class JointEpoch:
    """The filter's output after one frame (one epoch), all in the level frame.

    Attributes
    ----------
    t_s : frame time (s). T_level_imu : (4, 4) causal pose of the IMU.
    v_level_mps : (3,) velocity. spread_m : sqrt of the position covariance trace (m).
    gps_used : whether a GPS fix was applied at this frame (None: no fix offered).
    """

    t_s: float
    T_level_imu: np.ndarray
    v_level_mps: np.ndarray
    spread_m: float
    gps_used: bool | None


class JointFilter:
    """The joint ESKF as a step-able causal filter: one :meth:`step` per frame.

    :func:`run_joint` (batch) and :class:`odofuse.online.OnlineFusion` (one sample at a
    time) both drive this object, so their causal tracks are the same by construction.
    It keeps what the RTS smoother needs when ``record`` is True (:meth:`smoothed`).

    Parameters
    ----------
    init : initial state (``InitLike``: ``p_level_m``, ``v_level_mps``, ``R_level_imu``,
        optionally ``yaw_sigma_rad``). params : filter settings.
    use_imu, use_vo, use_gps : the sensors fused (an epoch may still lack a sample).
    gps_sigma_m : per-axis horizontal GPS std (m), required with ``use_gps``.
    vo_sigma_pos_m, vo_sigma_rot_rad : per-step VO stds, required with ``use_vo``.
    vo_noise : (6, 6) covariance of a VO step in the IMU frame
        (:func:`odofuse.fusion.inputs.vo_noise_imu`); None: isotropic from the two stds.
    use_speed : fuse forward-speed samples (``step(..., speed_mps=)``) with a scale-factor
        state (needs ``use_imu``: the speed is along the IMU's x axis).
    record : keep the posteriors/predictions/transitions for :meth:`smoothed`.
    """

    _t_streak: float | None  # when the current run of rejected GPS fixes began

    def __init__(self, init: Any, params: JointParams, *, use_imu: bool, use_vo: bool,
                 use_gps: bool, gps_sigma_m: float | None = None,
                 vo_sigma_pos_m: float | None = None, vo_sigma_rot_rad: float | None = None,
                 vo_noise: np.ndarray | None = None, record: bool = False,
                 use_speed: bool = False) -> None:
        if use_speed and not use_imu:
            raise FusionError("JointFilter: use_speed needs use_imu (the forward speed is "
                              "along the IMU's x axis)")
        if use_gps and gps_sigma_m is None:
            raise FusionError("JointFilter: use_gps needs gps_sigma_m")
        if use_vo and (vo_sigma_pos_m is None or vo_sigma_rot_rad is None):
            raise FusionError("JointFilter: use_vo needs vo_sigma_pos_m and vo_sigma_rot_rad")
        params = _with_gyro_priors(params)
        self.params = params
        self.use_imu, self.use_vo, self.use_gps = use_imu, use_vo, use_gps
        self.use_speed = use_speed
        self.n_speed = 0
        self.vo_sigma = cast("tuple[float, float]", (vo_sigma_pos_m, vo_sigma_rot_rad))  # use_vo
        self.vo_noise = None if vo_noise is None else np.asarray(vo_noise, float)
        self.gate = None if params.gps_gate_prob >= 1.0 else chi2_quantile(
            params.gps_gate_prob, 3)
        self.gps_sig = None if gps_sigma_m is None else gps_sigma_m * np.array(
            [1.0, 1.0, params.gps_vertical_factor])
        self.kf = EskfState(init.p_level_m, init.v_level_mps, init.R_level_imu,
                            _initial_sigmas(init, params, gps_sigma_m, use_vo),
                            eskf_params(params, use_vo), use_vo, use_speed)
        self.record = record
        self.x_f: list[Any] = []
        self.P_f: list[Any] = []
        self.x_p: list[Any] = [None]
        self.P_p: list[Any] = [None]
        self.F_p: list[Any] = [None]
        self._J_prev = np.eye(self.kf.n)  # the pose cloning, a linear map applied after each frame
        self._prev: tuple[float, np.ndarray | None, np.ndarray | None, bool] | None = None
        self.n_rejected, self.n_zupt, self.n_recover = 0, 0, 0
        self._streak, self._n_forced, self._t_streak = 0, 0, None
        self.d2: list[float] = []
        # log-likelihood of the GPS innovations, rejected fixes included: the evidence
        # the fixes give for the filter's noise model (JointParams.pos_rw_mps)
        self.gps_loglik = 0.0
        self.n_frames = 0
        self.n_bias_reopened = 0
        self._recent_u: list[np.ndarray] = []
        self._bias_fault_limit = chi2_quantile(params.bias_fault_prob, 3)

    def step(self, t_s: float, accel_mps2: np.ndarray | None = None,
             gyro_radps: np.ndarray | None = None, imu_gapfilled: bool = False,
             vo_T_imuprev_imucurr: np.ndarray | None = None,
             gps_p_level_m: np.ndarray | None = None, gps_gapfilled: bool = False,
             imu_gap: bool = False, speed_mps: float | None = None,
             vo_noise: np.ndarray | None = None,
             gps_cov_m2: np.ndarray | None = None) -> JointEpoch:
        """Process one frame: propagate from the previous one, then apply its updates.

        Parameters
        ----------
        t_s : frame time (s), increasing.
        accel_mps2, gyro_radps : (3,) IMU sample at the frame (IMU frame, specific force
            with gravity), or None (constant-velocity propagation, no ZUPT).
        imu_gapfilled : the sample is a gap fill (no measurement: constant velocity).
        vo_T_imuprev_imucurr : (4, 4) VO motion of the IMU from the previous frame, or None.
        gps_p_level_m : (3,) GPS fix at the frame (level frame, m), or None / NaN.
        gps_gapfilled : the fix belongs to a gap-filled record (skipped).
        imu_gap : the IMU stream has a gap since the previous frame: propagate the interval
            with the constant-velocity model, not one IMU step across it.
        speed_mps : forward speed at the frame (m/s), or None / NaN (used with
            ``use_speed``).
        vo_noise : (6, 6) covariance of this frame's VO step (IMU frame), or None (the
            filter's ``vo_noise``).
        gps_cov_m2 : (3, 3) ENU covariance the fix states (m^2), its measurement noise; None
            or non-finite: the filter's GPS sigma (``gps_sigma_m``, ``gps_vertical_factor``).
        """
        prm, kf = self.params, self.kf
        t_s = float(t_s)
        f = None if accel_mps2 is None else np.asarray(accel_mps2, float)
        w = None if gyro_radps is None else np.asarray(gyro_radps, float)
        filled = bool(imu_gapfilled) if self.use_imu else False
        if self._t_streak is None:
            self._t_streak = t_s
        if self._prev is not None:
            t0, f0, w0, filled0 = self._prev
            dt = t_s - t0
            if not dt > 0:
                raise FusionError(f"JointFilter.step: time {t_s} not after {t0}")
            if (self.use_imu and f0 is not None and f is not None
                    and not (filled0 or filled or imu_gap)):
                assert w0 is not None and w is not None  # the rates come with the forces
                F = kf.propagate_imu(f0, f, w0, w, dt)
            else:
                F = kf.propagate_cv(dt)
            if self.record:
                self.x_p.append(kf.nominal())
                self.P_p.append(kf.P.copy())
                self.F_p.append(F @ self._J_prev)
            if self.use_vo and vo_T_imuprev_imucurr is not None:
                kf.update_vo(np.asarray(vo_T_imuprev_imucurr, float), *self.vo_sigma,
                             self.vo_noise if vo_noise is None else vo_noise)
        if (self.use_imu and prm.zupt and f is not None and not filled
                and _stationary(f, cast(np.ndarray, w), kf.R, kf.ba, float(np.linalg.norm(kf.v)),
                                prm)):
            kf.update_zupt()
            self.n_zupt += 1
        elif prm.nhc and (self.use_imu or self.use_vo):
            kf.update_nhc()
        if self.use_speed and speed_mps is not None and np.isfinite(speed_mps):
            kf.update_speed(float(speed_mps), prm.speed_sigma_mps)
            self.n_speed += 1
        gps_used = None
        if (self.use_gps and gps_p_level_m is not None
                and np.all(np.isfinite(gps_p_level_m)) and not gps_gapfilled):
            gps_used = self._update_gps(np.asarray(gps_p_level_m, float), t_s, gps_cov_m2)
        if self.record:
            self.x_f.append(kf.nominal())
            self.P_f.append(kf.P.copy())
        if self.use_vo:
            self._J_prev = kf.clone_pose()
        self._prev = (t_s, f, w, filled)
        self.n_frames += 1
        return JointEpoch(t_s, make_T(kf.R, kf.p), kf.v.copy(),
                          float(np.sqrt(np.trace(kf.P[POS, POS]))), gps_used)

    def _update_gps(self, z: np.ndarray, t_s: float, cov_m2: np.ndarray | None = None) -> bool:
        """GPS update behind the gate, with gate recovery (``docs/joint_filter.md``); the
        noise is the fix's stated covariance ``cov_m2`` where finite, else the GPS sigma."""
        prm, kf = self.params, self.kf
        assert self.gps_sig is not None  # use_gps: checked in __init__
        R = None if cov_m2 is None or not np.all(np.isfinite(cov_m2)) else np.asarray(
            cov_m2, float)
        forced = self.gate is not None and self._streak >= prm.gps_max_rejects
        if forced and self._n_forced > 0:
            assert self._t_streak is not None  # set by the first step
            # gate recovery: a forced fix did not end the rejections, so widen P to
            # what the rejected fixes say, as process noise of this step (the
            # smoother's prediction covariance carries it too)
            self._as_process_noise(kf.recovery_noise(z, t_s - self._t_streak)
                                   + self._reopen_biases())
            self.n_recover += 1
        # the innovation covariance of z (a re-opening of the biases leaves P's position
        # block as it is, so it holds for the fault check and the update alike)
        S = kf.P[POS, POS] + (np.diag(self.gps_sig**2) if R is None else R)
        if prm.bias_fault_window > 0 and not forced:
            self._bias_fault_check(z, S)
        logdet_S = float(np.linalg.slogdet(S)[1])
        gate = None if forced else self.gate
        if R is None:
            ok, d2 = kf.update_position(z, self.gps_sig, gate)
        else:
            H = np.zeros((3, kf.n))
            H[:, POS] = np.eye(3)
            ok, d2 = kf.update(z - kf.p, H, R, gate)
        self.d2.append(d2)
        self.gps_loglik += -0.5 * (d2 + logdet_S + 3.0 * np.log(2.0 * np.pi))
        self.n_rejected += int(not ok)
        if not ok and self._streak == 0 and self._n_forced == 0:
            self._t_streak = t_s
        self._n_forced = self._n_forced + 1 if forced else (self._n_forced if not ok else 0)
        self._streak = 0 if ok else self._streak + 1
        return ok

    def _bias_fault_check(self, z: np.ndarray, S: np.ndarray) -> None:
        """IMU bias fault detection on the GPS innovations (before the update of ``z``;
        ``S``: its (3, 3) innovation covariance, m^2).

        A filter whose model holds has white innovations: the sum of the last ``w =
        bias_fault_window`` whitened innovations ``u = L^-1 (z - p)`` (``S = L L^T``, the
        innovation covariance) has ``|sum u|^2 / w ~ chi2(3)``. A bias the filter does not
        model (a step in the IMU biases: ``faults=imu_bias``) gives innovations with a
        persistent mean, which the sum sees long before the gate rejects a fix (fixes the
        gate rejects are left out of the sum: GPS jumps are outliers, not a bias). When the
        statistic exceeds its ``bias_fault_prob`` quantile, the bias states are re-opened
        (:meth:`_reopen_biases`) and the following fixes re-estimate them.
        """
        prm, kf = self.params, self.kf
        u = np.linalg.solve(np.linalg.cholesky(S), z - kf.p)
        if self.gate is not None and float(u @ u) > self.gate:
            return  # an outlier the gate rejects (a GPS jump) is no evidence of a bias
        self._recent_u.append(u)
        w = prm.bias_fault_window
        if len(self._recent_u) < w:
            return
        self._recent_u = self._recent_u[-w:]
        u = np.sum(self._recent_u, axis=0)
        if float(u @ u) / w > self._bias_fault_limit:
            self._as_process_noise(self._reopen_biases())
            self.n_bias_reopened += 1
            self._recent_u = []

    def _as_process_noise(self, Q: np.ndarray) -> None:
        """Record ``Q``, already added to ``P`` in this step, in the smoother's prediction
        covariance of this step too (no effect before the first propagation)."""
        if self.record and len(self.P_p) > 1 and self._prev is not None:
            self.P_p[-1] = self.P_p[-1] + Q

    def _reopen_biases(self) -> np.ndarray:
        """Raise the IMU bias stds to at least ``recovery_*_bias_sigma`` (gate recovery);
        returns the (n, n) covariance added (process noise of this step)."""
        prm, kf = self.params, self.kf
        add = np.zeros(kf.n)
        diag = np.diag(kf.P)
        add[ACC_BIAS] = np.maximum(prm.recovery_accel_bias_sigma_mps2**2 - diag[ACC_BIAS], 0.0)
        add[GYRO_BIAS] = np.maximum(prm.recovery_gyro_bias_sigma_radps**2 - diag[GYRO_BIAS],
                                    0.0)
        add[ATT] = np.maximum(prm.recovery_attitude_sigma_rad**2 - diag[ATT], 0.0)
        add[VEL] = np.maximum(prm.recovery_velocity_sigma_mps**2 - diag[VEL], 0.0)
        Q = np.diag(add)
        kf.P = kf.P + Q
        return Q

    def smoothed(self) -> tuple[list[Any], list[Any]]:
        """RTS-smoothed nominal states and covariances of every frame so far (needs
        ``record``): :func:`odofuse.fusion.smoother.rts_smoother` over the recorded pass."""
        if not self.record:
            raise FusionError("JointFilter.smoothed: the filter was made with record=False")
        n = self.kf.n
        return rts_smoother(self.x_f, self.P_f, self.x_p, self.P_p, self.F_p,
                            boxminus=lambda a, b: boxminus(a, b, n), boxplus=boxplus)


def make_filter(init: Any, params: JointParams, *, use_imu: bool, use_vo: bool, use_gps: bool,
                gps_sigma: Any = None, vo_sigma: Any = None,
                T_cam0_imu: np.ndarray | None = None, record: bool = False,
                who: str = "run_joint", use_speed: bool = False) -> JointFilter:
    """A :class:`JointFilter` from the sensors' ``SensorSigma`` (batch and online share it).

    Parameters
    ----------
    gps_sigma, vo_sigma : ``SensorSigma``-like of GPS (``position_m``) and vision
        (``position_m``, ``orientation_rad``, optional ``position_axes_m``), needed with
        ``use_gps`` / ``use_vo``. T_cam0_imu : (4, 4) IMU to cam0, needed with ``use_vo``.
    who : the caller, named in errors. use_speed : fuse forward speed
        (:class:`JointFilter`).
    """
    gps_m = (_positive_sigma(gps_sigma, "gps", "position_m", "GPS updates", who)
             if use_gps else None)
    vo_pos = vo_rot = vo_noise = None
    if use_vo:
        vo_pos = _positive_sigma(vo_sigma, "vision", "position_m", "VO updates", who)
        vo_rot = _positive_sigma(vo_sigma, "vision", "orientation_rad", "VO updates", who)
        if T_cam0_imu is None:
            raise FusionError(f"{who}: VO updates need T_cam0_imu")
        vo_noise = vo_noise_imu(vo_sigma, T_cam0_imu)
    return JointFilter(init, params, use_imu=use_imu, use_vo=use_vo, use_gps=use_gps,
                       gps_sigma_m=gps_m, vo_sigma_pos_m=vo_pos, vo_sigma_rot_rad=vo_rot,
                       vo_noise=vo_noise, record=record, use_speed=use_speed)


def filter_for(inputs: FusionInputs, params: JointParams, sensors: frozenset[str],
               record: bool = False) -> JointFilter:
    """The :class:`JointFilter` that :func:`run_joint` runs over ``inputs`` with ``sensors``
    (sigmas from ``inputs.sigmas``)."""
    if "imu" in sensors and inputs.imu is None:
        raise FusionError("run_joint: the joint filter needs raw IMU samples (inputs.imu)")
    use_vo, use_gps = "vision" in sensors, "gps" in sensors
    return make_filter(inputs.init, params, use_imu="imu" in sensors, use_vo=use_vo,
                       use_gps=use_gps, gps_sigma=inputs.sigma("gps") if use_gps else None,
                       vo_sigma=inputs.sigma("vision") if use_vo else None,
                       T_cam0_imu=inputs.T_cam0_imu, record=record,
                       use_speed="speed" in sensors)


def _per_frame_vo_noise(inputs: FusionInputs,
                        params: JointParams) -> list[np.ndarray | None] | None:
    """The (6, 6) VO noise of each step with ``vo_noise="per_frame"`` (None for a step
    whose VO gave no covariance: the calibrated noise), else None."""
    if params.vo_noise != "per_frame":
        return None
    C = inputs.vo_noise_imu_per_frame() * params.vo_noise_scale
    return [c if np.all(np.isfinite(c)) else None for c in C]


def run_joint(
    inputs: FusionInputs,
    params: JointParams | None = None,
    sensors: frozenset[str] | None = None,
    rng: np.random.Generator | None = None,
) -> FusionResult:
    """Run the joint ESKF over ``inputs`` using only ``sensors``.

    Parameters
    ----------
    inputs : estimator inputs (level frame). params : filter settings (defaults if None).
    sensors : subset of {"imu", "vision", "gps", "speed"}; None uses every sensor present
        (``speed`` needs ``imu``).
    rng : unused (the filter is deterministic); accepted for a uniform estimator API.

    Returns
    -------
    FusionResult with ``T_level_imu`` per frame, ``spread_m = sqrt(trace(P_pos))``, the
    (N, 6, 6) position-and-attitude block of the error covariance (``pos_att_cov``: the
    smoother's where smoothed) and ``info`` holding the GPS gating statistics, velocities
    and biases, the causal track (``T_level_imu_filtered``, ``spread_filtered_m``, its
    covariances ``pos_cov_filtered_m2``, ``pos_att_cov_filtered``), without GPS and with
    the smoother the cross-covariances of each frame's ``[position, attitude]`` errors with
    those of the frames in ``pos_att_cross_anchors`` (frame 0 and the first frame whose
    record was not filled in; ``pos_att_cross``, ``pos_att_cross_filtered``: (anchors, N,
    6, 6), :mod:`odofuse.fusion.cross_covariance`) and, with GPS, ``gps_loglik``:
    the Gaussian log-likelihood of the GPS innovations (no ground truth in it; its maximum
    over a noise figure calibrates that figure, ``JointParams.pos_rw_mps``).
    """
    del rng
    params = params or JointParams()
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    missing = sensors - inputs.available()
    if missing:
        raise FusionError(f"run_joint: sensors {sorted(missing)} requested but absent from inputs")
    t0 = time.perf_counter()
    smooth = params.smoother and ("gps" in sensors or params.smooth_without_gps)
    filt = filter_for(inputs, params, sensors, record=smooth)
    use_imu, use_vo, use_gps = filt.use_imu, filt.use_vo, filt.use_gps
    vo_T = inputs.vo_T_imuprev_imucurr() if use_vo else None
    vo_C = _per_frame_vo_noise(inputs, params) if use_vo else None
    z_gps = align_gps(inputs.t_s, inputs.gps) if use_gps else None
    c_gps = align_gps_cov(inputs.t_s, inputs.gps) if use_gps else None
    z_speed = align_speed(inputs.t_s, inputs.speed) if filt.use_speed else None
    f = inputs.imu.accel_mps2 if use_imu and inputs.imu is not None else None
    w = inputs.imu.gyro_radps if use_imu and inputs.imu is not None else None
    n = inputs.n
    T = np.empty((n, 4, 4))
    v_out, ba_out, bg_out = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    mount_out = np.empty((n, 2))
    scale_out = np.zeros(n)  # the speed sensor's scale-factor error, with speed
    spread = np.empty(n)
    cov = np.empty((n, 6, 6))  # [position, attitude] covariance per frame
    detected = np.zeros(n, bool)
    if use_imu:
        assert inputs.imu is not None  # filter_for checked it
        detected = gapfilled_imu_samples(inputs.imu)
        if inputs.imu_filled is not None:
            detected = detected | inputs.imu_filled
    gapfilled = detected if params.skip_gapfilled_imu else np.zeros(n, bool)
    # A GPS fix stamped with a gap-filled inertial record is part of the same filled
    # record of an integrated GNSS/INS (KITTI OXTS): it measures nothing either.
    gps_gapfilled = np.zeros(n, bool)
    if use_gps and use_imu and params.skip_gapfilled_gps:
        assert inputs.gps is not None  # use_gps: inputs.available() has it
        gps_gapfilled = detected & _stamped(inputs.t_s, inputs.gps.t_s)
    kf = filt.kf
    for k in range(n):
        vo_k = None
        # each array is there exactly when its sensor is fused
        if vo_T is not None and k > 0 and not cast(np.ndarray, inputs.vo_failed)[k - 1]:
            vo_k = vo_T[k - 1]
        ep = filt.step(inputs.t_s[k], None if f is None else f[k], None if w is None else w[k],
                       bool(gapfilled[k]), vo_k, None if z_gps is None else z_gps[k],
                       bool(gps_gapfilled[k]),
                       speed_mps=None if z_speed is None else float(z_speed[k]),
                       vo_noise=None if vo_C is None or vo_k is None else vo_C[k - 1],
                       gps_cov_m2=None if c_gps is None else c_gps[k])
        T[k] = ep.T_level_imu
        v_out[k], ba_out[k], bg_out[k] = kf.v, kf.ba, kf.bg
        mount_out[k] = kf.mount
        scale_out[k] = kf.speed_scale[0]
        spread[k] = ep.spread_m
        cov[k] = kf.P[_POS_ATT]
    filtered_T, filtered_spread, filtered_cov = T.copy(), spread.copy(), cov.copy()
    if smooth:
        x_s, P_s = filt.smoothed()
        for k, (x, P) in enumerate(zip(x_s, P_s)):
            T[k] = make_T(x.R, x.p)
            v_out[k], ba_out[k], bg_out[k], mount_out[k] = x.v, x.ba, x.bg, x.mount
            if filt.use_speed:
                scale_out[k] = x.speed_scale[0]
            spread[k] = np.sqrt(max(float(np.trace(P[POS, POS])), 0.0))
            cov[k] = P[_POS_ATT]
    cross = {}
    if smooth and not use_gps:
        # a track without an absolute sensor is scored relative to its first pose (or the
        # first whose record the logger did not fill in): its errors' cross-covariances with
        # that frame's give the covariance of the relative error
        real = None if inputs.imu_filled is None else ~np.asarray(inputs.imu_filled, bool)
        anchors = sorted({0, int(np.argmax(real)) if real is not None and real.any() else 0})
        pa = _POS_ATT[0].ravel()
        cross = {"pos_att_cross_anchors": np.array(anchors),
                 "pos_att_cross_filtered": np.stack([filtered_cross_covariance(
                     filt.P_f, filt.P_p, filt.F_p, pa, a) for a in anchors]),
                 "pos_att_cross": np.stack([smoothed_cross_covariance(
                     filt.P_f, filt.P_p, filt.F_p, P_s, pa, a) for a in anchors])}
    info = {
        "estimator": "joint",
        "sensors": sorted(sensors),
        "v_level_mps": v_out,
        "accel_bias_mps2": ba_out,
        "gyro_bias_radps": bg_out,
        "mount_pitch_yaw_rad": mount_out,
        "gps_mahalanobis2": np.asarray(filt.d2),
        "n_zupt": filt.n_zupt,
        "n_gate_recoveries": filt.n_recover,
        "n_bias_reopened": filt.n_bias_reopened,
        "motion_model": "imu" if use_imu else "constant_velocity",
        "imu_gapfilled": gapfilled,
        "gps_gapfilled": gps_gapfilled,
        "smoothed": smooth,
        "T_level_imu_filtered": filtered_T,
        "spread_filtered_m": filtered_spread,
        "pos_cov_filtered_m2": filtered_cov[:, :3, :3],
        "pos_att_cov_filtered": filtered_cov,
        **cross,
        "seconds": time.perf_counter() - t0,
    }
    if use_gps:
        info["gps_loglik"] = float(filt.gps_loglik)
    if filt.use_speed:
        info["n_speed_updates"] = filt.n_speed
        info["speed_scale"] = scale_out
    traj = Trajectory(inputs.t_s, T, world="level", body="imu")
    return FusionResult(traj, spread, n_gps_rejected=filt.n_rejected, info=info,
                        pos_att_cov=cov)
