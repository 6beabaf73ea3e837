"""The joint ESKF as a step-able causal filter (:class:`JointFilter`), one frame at a time.

:func:`odofuse.fusion.joint.run.run_joint` (batch) and :class:`odofuse.online.OnlineFusion`
(one sample at a time) both drive it; :func:`make_filter` builds it from the sensors'
sigmas. The GPS update has a chi-square gate with gate recovery and the IMU bias fault test
(``docs/joint_filter.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from odofuse.core.geometry import inv_T, make_T
from odofuse.core.imu.state import ImuBias
from odofuse.core.noise import chi2_quantile
from odofuse.errors import FusionError
from odofuse.fusion.eskf import (
    ACC_BIAS,
    ATT,
    GYRO_BIAS,
    POS,
    VEL,
    EskfState,
    boxminus,
    boxplus,
)
from odofuse.fusion.joint.prior import (
    eskf_params,
    gyro_bias_cov,
    initial_sigmas,
    with_gyro_priors,
)
from odofuse.fusion.joint.settings import JointParams, Zupt
from odofuse.fusion.smoother import rts_smoother
from odofuse.fusion.vo_frames import vo_noise_imu

__all__ = ["JointEpoch", "JointFilter", "anchored_pose", "make_filter"]


def _stationary(f: np.ndarray, w: np.ndarray, R_level_imu: np.ndarray, ba: np.ndarray,
                speed_mps: float, zupt: Zupt, gravity_mps2: float) -> bool:
    """Zero-velocity test of one sample (:class:`~odofuse.fusion.joint.settings.Zupt`).

    Parameters
    ----------
    f : (3,) specific force (IMU frame, m/s^2). w : (3,) rate (rad/s).
    R_level_imu : (3, 3) the filter's attitude. ba : (3,) accelerometer bias (m/s^2).
    speed_mps : the filter's speed. zupt : the thresholds. gravity_mps2 : gravity.
    """
    if not (speed_mps < zupt.max_speed_mps and np.linalg.norm(w) < zupt.max_gyro_radps
            and abs(np.linalg.norm(f) - gravity_mps2) < zupt.max_accel_mps2):
        return False
    a_xy = (R_level_imu @ (f - ba))[:2]
    return bool(np.hypot(a_xy[0], a_xy[1]) < zupt.max_accel_mps2)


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
    T_level_imu_anchor : (4, 4) the anchor frame's pose as the fixed-point smoother
        estimates it from every measurement so far (``step(..., anchor=True)``,
        :mod:`odofuse.fusion.fixed_point`), or None before an anchor. A track relative to
        the anchor is ``T_anchor|a (T_level_imu_anchor)^-1 T_level_imu``
        (:func:`anchored_pose`).
    """

    t_s: float
    T_level_imu: np.ndarray
    v_level_mps: np.ndarray
    spread_m: float
    gps_used: bool | None
    T_level_imu_anchor: np.ndarray | None


def anchored_pose(T_level_imu: np.ndarray, T_anchor_now: np.ndarray,
                  T_anchor_then: np.ndarray) -> np.ndarray:
    """(..., 4, 4) a causal pose relative to its anchor, written from the anchor's pose as
    it was estimated at the anchor frame: ``T_anchor_then (T_anchor_now)^-1 T_level_imu``,
    with ``T_anchor_now`` the fixed-point estimate at the same frame
    (:attr:`JointEpoch.T_level_imu_anchor`). At the anchor frame it is the pose itself."""
    return np.asarray(T_anchor_then, float) @ inv_T(T_anchor_now) @ T_level_imu


class JointFilter:
    """The joint ESKF as a step-able causal filter: one :meth:`step` per frame.

    :func:`~odofuse.fusion.joint.run.run_joint` (batch) and
    :class:`odofuse.online.OnlineFusion` (one sample at a time) both drive this object, so
    their causal tracks are the same by construction.
    It keeps what the RTS smoother needs when ``record`` is True (:meth:`smoothed`).

    Parameters
    ----------
    init : initial state (``InitLike``: ``p_level_m``, ``v_level_mps``, ``R_level_imu``,
        optionally ``yaw_sigma_rad``). params : filter settings.
    use_imu, use_vo, use_gps : the sensors fused (an epoch may still lack a sample).
    gps_sigma_m : per-axis horizontal GPS std (m), required with ``use_gps``.
    vo_sigma_pos_m, vo_sigma_rot_rad : per-step VO stds, required with ``use_vo``.
    vo_noise : (6, 6) covariance of a VO step in the IMU frame
        (:func:`odofuse.fusion.vo_frames.vo_noise_imu`); None: isotropic from the two stds.
    use_speed : fuse forward-speed samples (``step(..., speed_mps=)``) with a scale-factor
        state (needs ``use_imu``: the speed is along the IMU's x axis).
    record : keep the posteriors/predictions/transitions for :meth:`smoothed`.
    imu_bias : the initial IMU biases (:class:`~odofuse.core.imu.ImuBias`), the ones IMU
        alone subtracts; None: zero
        (:func:`~odofuse.fusion.joint.prior.initial_sigmas` gives their stds).
    imu_records_per_sample : how many logged records each IMU sample averages
        (``ImuSamples.records_per_sample``): the gyro's end-sample weight is one record's
        (:func:`~odofuse.fusion.joint.prior.eskf_params`).
    """

    _t_streak: float | None  # when the current run of rejected GPS fixes began

    def __init__(self, init: Any, params: JointParams, *, use_imu: bool, use_vo: bool,
                 use_gps: bool, gps_sigma_m: float | None = None,
                 vo_sigma_pos_m: float | None = None, vo_sigma_rot_rad: float | None = None,
                 vo_noise: np.ndarray | None = None, record: bool = False,
                 use_speed: bool = False, imu_bias: ImuBias | None = None,
                 imu_records_per_sample: int = 1) -> None:
        if use_speed and not use_imu:
            raise FusionError("JointFilter: use_speed needs use_imu (the forward speed is "
                              "along the IMU's x axis)")
        if use_gps and gps_sigma_m is None:
            raise FusionError("JointFilter: use_gps needs gps_sigma_m")
        if use_vo and (vo_sigma_pos_m is None or vo_sigma_rot_rad is None):
            raise FusionError("JointFilter: use_vo needs vo_sigma_pos_m and vo_sigma_rot_rad")
        params = with_gyro_priors(params)
        self.params = params
        self.use_imu, self.use_vo, self.use_gps = use_imu, use_vo, use_gps
        self.use_speed = use_speed
        self.n_speed = 0
        self.vo_sigma = cast("tuple[float, float]", (vo_sigma_pos_m, vo_sigma_rot_rad))  # use_vo
        self.vo_noise = None if vo_noise is None else np.asarray(vo_noise, float)
        self.gate = None if params.gps.gate_prob >= 1.0 else chi2_quantile(
            params.gps.gate_prob, 3)
        self.gps_sig = None if gps_sigma_m is None else gps_sigma_m * np.array(
            [1.0, 1.0, params.gps.vertical_factor])
        self.kf = EskfState(init.p_level_m, init.v_level_mps, init.R_level_imu,
                            initial_sigmas(init, params, gps_sigma_m, use_vo, imu_bias),
                            eskf_params(params, use_vo, use_gps or use_speed,
                                        imu_records_per_sample), use_vo,
                            use_speed)
        bias_cov = gyro_bias_cov(init, params, use_vo, imu_bias)
        if bias_cov is not None:
            self.kf.P[GYRO_BIAS, GYRO_BIAS] = bias_cov
        if imu_bias is not None and use_imu:
            self.kf.ba, self.kf.bg = imu_bias.accel_mps2.copy(), imu_bias.gyro_radps.copy()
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
        # the fixes give for the filter's noise model (``fusion.joint.motion.pos_rw_m_per_sqrt_s``)
        self.gps_loglik = 0.0
        # and of the VO innovations (every VO step is applied: VO has no gate)
        self.vo_loglik = 0.0
        self.n_frames = 0
        self._t_anchor = 0.0  # time of the fixed-point anchor (step(..., anchor=True))
        self.n_bias_reopened = 0
        self._recent_u: list[np.ndarray] = []
        self._bias_fault_limit = chi2_quantile(params.bias_fault.prob, 3)

    def step(self, t_s: float, accel_mps2: np.ndarray | None = None,
             gyro_radps: np.ndarray | None = None, imu_gapfilled: bool = False,
             vo_T_imuprev_imucurr: np.ndarray | None = None,
             gps_p_level_m: np.ndarray | None = None, gps_gapfilled: bool = False,
             imu_gap: bool = False, speed_mps: float | None = None,
             vo_noise: np.ndarray | None = None,
             gps_cov_m2: np.ndarray | None = None, anchor: bool = False) -> JointEpoch:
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
            or non-finite: the filter's GPS sigma (``gps_sigma_m``,
            ``fusion.joint.gps.vertical_factor``).
        anchor : this frame is the anchor of a relative track: from it on, a fixed-point
            smoother re-estimates its pose (:attr:`JointEpoch.T_level_imu_anchor`).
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
                self.vo_loglik += kf.update_vo(np.asarray(vo_T_imuprev_imucurr, float),
                                               *self.vo_sigma,
                                               self.vo_noise if vo_noise is None else vo_noise)
        if (self.use_imu and prm.zupt.enabled and f is not None and not filled
                and _stationary(f, cast(np.ndarray, w), kf.R, kf.ba, float(np.linalg.norm(kf.v)),
                                prm.zupt, prm.imu.gravity_mps2)):
            kf.update_zupt()
            self.n_zupt += 1
        elif prm.nhc.enabled and (self.use_imu or self.use_vo):
            kf.update_nhc()
        if self.use_speed and speed_mps is not None and np.isfinite(speed_mps):
            kf.update_speed(float(speed_mps), prm.speed.sigma_mps)
            self.n_speed += 1
        gps_used = None
        if (self.use_gps and gps_p_level_m is not None
                and np.all(np.isfinite(gps_p_level_m)) and not gps_gapfilled):
            gps_used = self._update_gps(np.asarray(gps_p_level_m, float), t_s, gps_cov_m2)
        if self.record:
            self.x_f.append(kf.nominal())
            self.P_f.append(kf.P.copy())
        if anchor:
            kf.start_fixed_point()
            self._t_anchor = t_s
        window = prm.smoother.fixed_point_window_s
        if (kf.fixed_point is not None and not kf.fixed_point.frozen and window is not None
                and t_s - self._t_anchor >= window):
            kf.fixed_point = kf.fixed_point.freeze()
        if self.use_vo:
            self._J_prev = kf.clone_pose()
        self._prev = (t_s, f, w, filled)
        self.n_frames += 1
        return JointEpoch(t_s, make_T(kf.R, kf.p), kf.v.copy(),
                          float(np.sqrt(np.trace(kf.P[POS, POS]))), gps_used,
                          None if kf.fixed_point is None else kf.fixed_point.T_level_imu)

    def _update_gps(self, z: np.ndarray, t_s: float, cov_m2: np.ndarray | None = None) -> bool:
        """GPS update behind the gate, with gate recovery (``docs/joint_filter.md``); the
        noise is the fix's stated covariance ``cov_m2`` where finite, else the GPS sigma."""
        prm, kf = self.params, self.kf
        assert self.gps_sig is not None  # use_gps: checked in __init__
        R = None if cov_m2 is None or not np.all(np.isfinite(cov_m2)) else np.asarray(
            cov_m2, float)
        forced = self.gate is not None and self._streak >= prm.gps.max_rejects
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
        if prm.bias_fault.window > 0 and not forced:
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

        A filter whose model holds has white innovations: the sum of the last ``w``
        (``fusion.joint.bias_fault.window``) whitened innovations ``u = L^-1 (z - p)``
        (``S = L L^T``, the innovation covariance) has ``|sum u|^2 / w ~ chi2(3)``. A bias
        the filter does not model (a step in the IMU biases: ``faults=imu_bias``) gives
        innovations with a persistent mean, which the sum sees long before the gate rejects a
        fix (fixes the gate rejects are left out of the sum: GPS jumps are outliers, not a
        bias). When the statistic exceeds its ``bias_fault.prob`` quantile, the bias states
        are re-opened (:meth:`_reopen_biases`) and the following fixes re-estimate them.
        """
        prm, kf = self.params, self.kf
        u = np.linalg.solve(np.linalg.cholesky(S), z - kf.p)
        if self.gate is not None and float(u @ u) > self.gate:
            return  # an outlier the gate rejects (a GPS jump) is no evidence of a bias
        self._recent_u.append(u)
        w = prm.bias_fault.window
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
        """Raise the IMU bias, attitude and velocity stds to at least the
        ``fusion.joint.bias_fault.recovery_*`` ones (a detected fault, a gate recovery);
        returns the (n, n) covariance added (process noise of this step)."""
        bf, kf = self.params.bias_fault, self.kf
        add = np.zeros(kf.n)
        diag = np.diag(kf.P)
        add[ACC_BIAS] = np.maximum(bf.recovery_accel_bias_sigma_mps2**2 - diag[ACC_BIAS], 0.0)
        add[GYRO_BIAS] = np.maximum(bf.recovery_gyro_bias_sigma_radps**2 - diag[GYRO_BIAS], 0.0)
        add[ATT] = np.maximum(bf.recovery_attitude_sigma_rad**2 - diag[ATT], 0.0)
        add[VEL] = np.maximum(bf.recovery_velocity_sigma_mps**2 - diag[VEL], 0.0)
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
                who: str = "run_joint", use_speed: bool = False,
                imu_bias: ImuBias | None = None, imu_records_per_sample: int = 1) -> JointFilter:
    """A :class:`JointFilter` from the sensors' ``SensorSigma`` (batch and online share it).

    Parameters
    ----------
    gps_sigma, vo_sigma : ``SensorSigma``-like of GPS (``position_m``) and vision
        (``position_m``, ``orientation_rad``, optional ``position_axes_m``), needed with
        ``use_gps`` / ``use_vo``. T_cam0_imu : (4, 4) IMU to cam0, needed with ``use_vo``.
    who : the caller, named in errors. use_speed : fuse forward speed
        (:class:`JointFilter`). imu_bias : the initial IMU biases (:class:`JointFilter`).
    imu_records_per_sample : how many logged records each IMU sample averages
        (``ImuSamples.records_per_sample``; :func:`~odofuse.fusion.joint.prior.eskf_params`).
    """
    gps_m = (_positive_sigma(gps_sigma, "gps", "position_m", "GPS updates", who)
             if use_gps else None)
    vo_pos = vo_rot = vo_noise = None
    if use_vo:
        vo_pos = _positive_sigma(vo_sigma, "vision", "position_m", "VO updates", who)
        vo_rot = _positive_sigma(vo_sigma, "vision", "orientation_rad", "VO updates", who)
        if T_cam0_imu is None:
            raise FusionError(f"{who}: VO updates need T_cam0_imu")
        vo_noise = vo_noise_imu(vo_sigma, T_cam0_imu, moment=params.vo.noise == "moment")
    return JointFilter(init, params, use_imu=use_imu, use_vo=use_vo, use_gps=use_gps,
                       gps_sigma_m=gps_m, vo_sigma_pos_m=vo_pos, vo_sigma_rot_rad=vo_rot,
                       vo_noise=vo_noise, record=record, use_speed=use_speed,
                       imu_bias=imu_bias, imu_records_per_sample=imu_records_per_sample)

