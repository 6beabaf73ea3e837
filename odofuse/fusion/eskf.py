"""The joint filter's state: nominal state, error covariance, propagation and updates.

Nominal state: ``p_level_m`` (3), ``v_level_mps`` (3), ``R_level_imu`` (3x3),
``accel_bias_mps2`` (3), ``gyro_bias_radps`` (3), ``mount_rad`` (2: pitch and yaw of the
vehicle's direction of travel in the IMU frame), with VO a clone of the previous pose
(``clone_p``, ``clone_R``), and with a speed sensor its scale-factor error ``speed_scale``
(1: the sensor reads ``(1 + s)`` times the forward speed); with VO also ``vo_bore`` (2:
pitch and yaw of VO's direction of travel against the IMU's,
:mod:`odofuse.fusion.vo_update`), ``vo_scale`` (1: VO reads ``(1 + s)`` times the motion)
and ``vo_drift`` (3: VO's rotation error per metre travelled, rad/m).
Error state (17; 29 with VO; one more with the speed scale, last): ``[dp, dv, dtheta, dba,
dbg, dmount, dclone_p, dclone_theta, dvo_bore, dvo_scale, dvo_drift, ds]``
(:mod:`odofuse.fusion.eskf_layout`), attitude errors in the level frame (``R_true =
exp(dtheta) R``). :class:`Nominal` names the nominal state, :func:`boxplus` /
:func:`boxminus` map between the two. The state is handed its noise figures and constraint
sigmas (:class:`EskfParams`; the caller picks them for its sensor set). Propagation
returns its transition so that a smoother (:func:`odofuse.fusion.smoother.rts_smoother`)
can use it. Pure numpy (Sola 2017, "Quaternion kinematics for the error-state Kalman
filter").
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from odofuse.core.geometry import so3_exp, so3_log
from odofuse.fusion.eskf_layout import (
    ACC_BIAS,
    ATT,
    CLONE_ATT,
    CLONE_POS,
    GYRO_BIAS,
    MOUNT,
    N_BASE,
    N_CLONE,
    POS,
    VEL,
    VO_BORE,
    VO_DRIFT,
    VO_SCALE,
    has_clone,
    has_speed_scale,
    skew,
)
from odofuse.fusion.eskf_params import EskfParams
from odofuse.fusion.fixed_point import FixedPointPose
from odofuse.fusion.vo_update import vo_model

__all__ = ["EskfParams", "EskfState", "Nominal", "boxplus", "boxminus", "N_BASE", "N_CLONE",
           "POS", "VEL", "ATT", "ACC_BIAS", "GYRO_BIAS", "CLONE_POS", "CLONE_ATT", "VO_BORE",
           "VO_SCALE", "VO_DRIFT", "has_speed_scale", "skew"]

_P, _V, _TH, _BA, _BG, _MT = POS, VEL, ATT, ACC_BIAS, GYRO_BIAS, MOUNT
_CP, _CT = CLONE_POS, CLONE_ATT


class Nominal(NamedTuple):
    """The nominal state (:meth:`EskfState.nominal`).

    Attributes
    ----------
    p, v : (3,) position (m) and velocity (m/s), level frame. R : (3, 3) ``R_level_imu``.
    ba, bg : (3,) accelerometer (m/s^2) and gyro (rad/s) biases.
    mount : (2,) mounting pitch and yaw (rad).
    clone_p, clone_R : the clone of the previous pose (position m, attitude), meaningful
        with VO.
    vo_bore : (2,) VO boresight pitch and yaw (rad), meaningful with VO.
    vo_scale : (1,) VO's distance scale-factor error, meaningful with VO.
    vo_drift : (3,) VO's rotation error per metre travelled, in the current IMU frame
        (rad/m), meaningful with VO.
    speed_scale : (1,) the speed sensor's scale-factor error; None without a speed sensor.
    """

    p: np.ndarray
    v: np.ndarray
    R: np.ndarray
    ba: np.ndarray
    bg: np.ndarray
    mount: np.ndarray
    clone_p: np.ndarray
    clone_R: np.ndarray
    vo_bore: np.ndarray
    vo_scale: np.ndarray
    vo_drift: np.ndarray
    speed_scale: np.ndarray | None = None


class EskfState:
    """Nominal state + error covariance (17, or 29 with the pose clone and VO's own states;
    +1 with the speed scale)."""

    def __init__(self, p_level_m: np.ndarray, v_level_mps: np.ndarray,
                 R_level_imu: np.ndarray, sigma0: np.ndarray, params: EskfParams,
                 use_vo: bool, use_speed: bool = False) -> None:
        """Start at the given pose and velocity with a diagonal error covariance.

        Parameters
        ----------
        p_level_m, v_level_mps : (3,) initial position (m) and velocity (m/s), level frame.
        R_level_imu : (3, 3) initial attitude. sigma0 : (17,) initial error stds in the
            order ``[dp, dv, dtheta, dba, dbg, dmount]``.
        params : the noise figures and constraints' sigmas.
        use_vo : carry a clone of the previous pose and VO's boresight, scale and drift (12
            more error states) for VO updates.
        use_speed : carry the speed sensor's scale factor (one more error state, prior std
            ``params.speed_scale_sigma``, random walk ``params.speed_scale_rw_per_sqrt_s``).
        """
        self.prm = params
        self.p = np.asarray(p_level_m, float).copy()
        self.v = np.asarray(v_level_mps, float).copy()
        self.R = np.asarray(R_level_imu, float).copy()
        self.ba = np.zeros(3)
        self.bg = np.zeros(3)
        self.g = np.array([0.0, 0.0, -params.gravity_mps2])
        self.mount = np.zeros(2)
        self.vo_bore = np.zeros(2)
        self.vo_scale = np.zeros(1)
        self.vo_drift = np.zeros(3)
        self.n = (N_CLONE if use_vo else N_BASE) + int(use_speed)
        # the fixed-point smoothed pose of an anchor frame (:meth:`start_fixed_point`)
        self.fixed_point: FixedPointPose | None = None
        self.use_speed = use_speed
        self.speed_scale = np.zeros(1)
        d = np.asarray(sigma0, float)
        self.P = np.zeros((self.n, self.n))
        self.P[:N_BASE, :N_BASE] = np.diag(d**2)
        # random walks of the slowly varying states, per second (an angle or factor whose
        # prior std is 0 stays fixed); propagation adds ``q_rw dt``
        self.q_rw = np.zeros(self.n)
        self.q_rw[_BA] = params.accel_bias_rw_mps2_per_sqrt_s**2
        self.q_rw[_BG] = params.gyro_bias_rw_radps_per_sqrt_s**2
        self.q_rw[_MT] = np.where(d[15:17] > 0, params.mount_rw_rad_per_sqrt_s**2, 0.0)
        if use_speed:
            self.P[-1, -1] = params.speed_scale_sigma**2
            self.q_rw[-1] = params.speed_scale_rw_per_sqrt_s**2
        self.clone_p, self.clone_R = self.p.copy(), self.R.copy()
        if use_vo:
            self.clone_pose()
            bore_var = params.vo_bore_sigma_rad**2 * np.array(
                [1.0 if params.vo_bore_pitch else 0.0, 1.0])  # (pitch, yaw)
            self.P[VO_BORE, VO_BORE] = np.diag(bore_var)
            self.q_rw[VO_BORE] = np.where(bore_var > 0, params.vo_bore_rw_rad_per_sqrt_s**2, 0.0)
            self.P[VO_SCALE, VO_SCALE] = params.vo_scale_sigma**2
            if params.vo_scale_sigma > 0:
                self.q_rw[VO_SCALE] = params.vo_scale_rw_per_sqrt_s**2
            self.P[VO_DRIFT, VO_DRIFT] = np.eye(3) * params.vo_drift_sigma_rad_per_m**2
            if params.vo_drift_sigma_rad_per_m > 0:
                self.q_rw[VO_DRIFT] = params.vo_drift_rw_rad_per_m_per_sqrt_s**2

    # -- propagation -------------------------------------------------------------------
    def propagate_imu(self, f0: np.ndarray, f1: np.ndarray, w0: np.ndarray, w1: np.ndarray,
                      dt: float) -> np.ndarray:
        """Trapezoid step between samples (f0, w0) and (f1, w1), ``dt`` seconds apart.

        Returns the (n, n) error-state transition of the step."""
        prm = self.prm
        wg, wa = prm.gyro_end_weight, prm.accel_end_weight
        w = (1.0 - wg) * w0 + wg * w1 - self.bg
        R0 = self.R
        R1 = R0 @ so3_exp(w * dt)
        a0 = R0 @ (f0 - self.ba) + self.g
        a1 = R1 @ (f1 - self.ba) + self.g
        a = (1.0 - wa) * a0 + wa * a1
        self.p = self.p + self.v * dt + 0.5 * a * dt * dt
        self.v = self.v + a * dt
        Rm = 0.5 * (R0 + R1)
        F = np.eye(self.n)
        F[_P, _V] = np.eye(3) * dt
        F_vth = -skew(a - self.g) * dt
        F[_V, _TH] = F_vth
        F[_P, _TH] = 0.5 * F_vth * dt
        F[_V, _BA] = -Rm * dt
        F[_P, _BA] = -0.5 * Rm * dt * dt
        F[_TH, _BG] = -Rm * dt
        q = self.q_rw * dt
        q[_P] = prm.pos_rw_m_per_sqrt_s**2 * dt
        q[_V] = prm.accel_noise_density_mps2_per_sqrt_hz**2 * dt
        q[_TH] = prm.gyro_noise_density_radps_per_sqrt_hz**2 * dt
        if prm.gyro_yaw_noise_density_radps_per_sqrt_hz is not None:
            q[_TH.stop - 1] = prm.gyro_yaw_noise_density_radps_per_sqrt_hz**2 * dt
        self.R = R1
        self.P = F @ self.P @ F.T + np.diag(q)
        if self.fixed_point is not None:
            self.fixed_point = self.fixed_point.propagated(F)
        return F

    def propagate_cv(self, dt: float) -> np.ndarray:
        """Constant velocity, constant attitude (no IMU); returns the transition."""
        prm = self.prm
        self.p = self.p + self.v * dt
        F = np.eye(self.n)
        F[_P, _V] = np.eye(3) * dt
        q = self.q_rw * dt
        q[_P] = (prm.cv_accel_noise_density_mps2_per_sqrt_hz * dt * dt / 2) ** 2
        q[_V] = prm.cv_accel_noise_density_mps2_per_sqrt_hz**2 * dt
        q[_TH] = prm.cv_gyro_noise_density_radps_per_sqrt_hz**2 * dt
        self.P = F @ self.P @ F.T + np.diag(q)
        if self.fixed_point is not None:
            self.fixed_point = self.fixed_point.propagated(F)
        return F

    def start_fixed_point(self) -> FixedPointPose:
        """Anchor a fixed-point smoother on the current pose
        (:class:`~odofuse.fusion.fixed_point.FixedPointPose`): from now on every propagation
        and update also corrects the estimate of this pose."""
        idx = np.r_[_P.start:_P.stop, _TH.start:_TH.stop]
        self.fixed_point = FixedPointPose.start(self.p, self.R, self.P, idx)
        return self.fixed_point

    # -- updates -----------------------------------------------------------------------
    def update(self, r: np.ndarray, H: np.ndarray, Rm: np.ndarray, gate: float | None = None
               ) -> tuple[bool, float]:
        """Kalman update with residual ``r``; returns (applied, squared Mahalanobis)."""
        applied, d2, _ = self._update(r, H, Rm, gate)
        return applied, d2

    def _update(self, r: np.ndarray, H: np.ndarray, Rm: np.ndarray, gate: float | None
                ) -> tuple[bool, float, np.ndarray]:
        """:meth:`update`, also returning the innovation covariance ``S``."""
        PHt = self.P @ H.T
        S = H @ PHt + Rm
        d2 = float(r @ np.linalg.solve(S, r))
        if gate is not None and d2 > gate:
            return False, d2, S
        K = np.linalg.solve(S, PHt.T).T
        if self.fixed_point is not None:
            self.fixed_point = self.fixed_point.updated(r, H, S, K)
        dx = K @ r
        I_KH = np.eye(self.n) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ Rm @ K.T
        self._inject(dx)
        return True, d2, S

    def _inject(self, dx: np.ndarray) -> None:
        self.set_nominal(boxplus(self.nominal(), dx))

    def nominal(self) -> Nominal:
        """Copy of the nominal state (``speed_scale`` None without the speed sensor)."""
        return Nominal(self.p.copy(), self.v.copy(), self.R.copy(), self.ba.copy(),
                       self.bg.copy(), self.mount.copy(), self.clone_p.copy(),
                       self.clone_R.copy(), self.vo_bore.copy(), self.vo_scale.copy(),
                       self.vo_drift.copy(),
                       self.speed_scale.copy() if self.use_speed else None)

    def set_nominal(self, x: Nominal) -> None:
        """Make ``x`` the nominal state (its arrays, not copies; the covariance stays)."""
        self.p, self.v, self.R, self.ba, self.bg = x.p, x.v, x.R, x.ba, x.bg
        self.mount, self.clone_p, self.clone_R = x.mount, x.clone_p, x.clone_R
        self.vo_bore, self.vo_scale, self.vo_drift = x.vo_bore, x.vo_scale, x.vo_drift
        if self.use_speed:
            assert x.speed_scale is not None  # a state with the speed scale has one
            self.speed_scale = x.speed_scale

    def clone_pose(self) -> np.ndarray:
        """Copy the current pose (and its covariance) into the clone slots.

        Returns the (n, n) linear map of the cloning (``clone := pose``), part of the next
        step's transition for a smoother."""
        self.clone_p, self.clone_R = self.p.copy(), self.R.copy()
        J = np.eye(self.n)
        J[_CP] = 0.0
        J[_CT] = 0.0
        J[_CP, _P] = np.eye(3)
        J[_CT, _TH] = np.eye(3)
        self.P = J @ self.P @ J.T
        if self.fixed_point is not None:
            self.fixed_point = self.fixed_point.propagated(J)
        return J

    def recovery_noise(self, z: np.ndarray, dt_streak_s: float) -> np.ndarray:
        """Widen the position/velocity covariance to the innovation; returns what was added.

        After a run of rejected fixes the innovation ``r = z - p`` (m) is the filter's own
        error: the position variance per axis is raised to at least ``r_i^2``, the velocity
        variance to at least ``(r_i / dt_streak_s)^2`` (the error grew over the run,
        ``dt_streak_s`` seconds from its first fix). A diagonal, so what is added is a
        valid process noise.

        Returns
        -------
        (n, n) covariance added to ``P`` (to add to the smoother's prediction covariance).
        """
        r = np.abs(np.asarray(z, float) - self.p)
        dt = max(dt_streak_s, 0.1)
        add = np.zeros(self.n)
        diag = np.diag(self.P)
        add[_P] = np.maximum(r**2 - diag[_P], 0.0)
        add[_V] = np.maximum((r / dt) ** 2 - diag[_V], 0.0)
        Q = np.diag(add)
        self.P = self.P + Q
        return Q

    def update_position(self, z: np.ndarray, sigma_m: np.ndarray, gate: float | None
                        ) -> tuple[bool, float]:
        H = np.zeros((3, self.n))
        H[:, _P] = np.eye(3)
        return self.update(z - self.p, H, np.diag(sigma_m**2), gate)

    def update_nhc(self) -> None:
        prm = self.prm
        rows = [0] if prm.nhc_vertical_sigma_mps is None else [0, 1]
        sig = np.array([prm.nhc_lateral_sigma_mps, prm.nhc_vertical_sigma_mps or 0.0])[rows]
        Rt = self.R.T
        vb = Rt @ self.v
        # Vehicle-frame velocity to first order in the mounting angles (pitch m0, yaw m1):
        # lateral = vb_y - m1 vb_x, vertical = vb_z + m0 vb_x.
        h = np.array([vb[1] - self.mount[1] * vb[0], vb[2] + self.mount[0] * vb[0]])
        J = np.array([[-self.mount[1], 1.0, 0.0], [self.mount[0], 0.0, 1.0]])
        H = np.zeros((2, self.n))
        H[:, _V] = J @ Rt
        H[:, _TH] = J @ Rt @ skew(self.v)
        H[0, 16] = -vb[0]
        H[1, 15] = vb[0]
        self.update(-h[rows], H[rows], np.diag(sig**2))

    def update_speed(self, speed_mps: float, sigma_mps: float) -> tuple[bool, float]:
        """Forward-speed update: ``z = (1 + s) (R^T v)_x`` (the IMU's x axis, the car's
        forward axis to first order in the mounting angles), ``s`` the scale factor.

        The Jacobians follow :meth:`update_nhc`: ``d(R^T v)/dtheta = R^T [v]_x``.
        Returns (applied, squared Mahalanobis)."""
        h, H = self.speed_model()
        r = np.array([float(speed_mps) - h])
        return self.update(r, H, np.array([[sigma_mps**2]]))

    def speed_model(self) -> tuple[float, np.ndarray]:
        """The predicted forward-speed reading ``(1 + s) (R^T v)_x`` (m/s) and its (1, n)
        Jacobian in the error state (:meth:`update_speed`)."""
        if not self.use_speed:
            raise ValueError("EskfState.speed_model: the state has no speed scale "
                             "(use_speed=False)")
        Rt = self.R.T
        vb = Rt @ self.v
        k = 1.0 + float(self.speed_scale[0])
        H = np.zeros((1, self.n))
        H[0, _V] = k * Rt[0]
        H[0, _TH] = k * (Rt @ skew(self.v))[0]
        H[0, -1] = vb[0]
        return k * float(vb[0]), H

    def update_zupt(self) -> None:
        H = np.zeros((3, self.n))
        H[:, _V] = np.eye(3)
        self.update(-self.v, H, np.eye(3) * self.prm.zupt_sigma_mps**2)

    def update_vo(self, T_rel: np.ndarray, sigma_pos_m: float, sigma_rot_rad: float,
                  noise: np.ndarray | None = None) -> float:
        """Relative pose ``T_imuprev_imucurr`` between the clone and the current pose
        (:func:`odofuse.fusion.vo_update.vo_model`); returns the Gaussian log-likelihood of
        its innovation, ``-0.5 (d2 + log det S + 6 log 2 pi)``.

        ``noise`` : (6, 6) covariance of ``[translation (m, previous IMU frame), rotation
        error (rad, current IMU frame)]`` (:meth:`odofuse.fusion.inputs.FusionInputs.
        vo_noise_imu`); None: isotropic, ``sigma_pos_m`` and ``sigma_rot_rad`` per axis."""
        r, H = vo_model(self, T_rel)
        if noise is None:
            noise = np.diag(np.r_[np.full(3, sigma_pos_m**2), np.full(3, sigma_rot_rad**2)])
        _, d2, S = self._update(r, H, noise, None)
        return -0.5 * (d2 + float(np.linalg.slogdet(S)[1]) + 6.0 * np.log(2.0 * np.pi))


def _scale(x: Nominal) -> np.ndarray:
    if x.speed_scale is None:
        raise ValueError("eskf: an error state with the speed scale needs a nominal state "
                         "with one (speed_scale is None)")
    return x.speed_scale


def boxminus(a: Nominal, b: Nominal, n: int) -> np.ndarray:
    """Error state ``dx`` with ``a = b (+) dx`` (attitude errors in the level frame)."""
    dx = np.zeros(n)
    dx[_P], dx[_V] = a.p - b.p, a.v - b.v
    dx[_TH] = so3_log(a.R @ b.R.T)
    dx[_BA], dx[_BG], dx[_MT] = a.ba - b.ba, a.bg - b.bg, a.mount - b.mount
    if has_clone(n):
        dx[_CP], dx[_CT] = a.clone_p - b.clone_p, so3_log(a.clone_R @ b.clone_R.T)
        dx[VO_BORE], dx[VO_SCALE] = a.vo_bore - b.vo_bore, a.vo_scale - b.vo_scale
        dx[VO_DRIFT] = a.vo_drift - b.vo_drift
    if has_speed_scale(n):
        dx[-1] = _scale(a)[0] - _scale(b)[0]
    return dx


def boxplus(x: Nominal, dx: np.ndarray) -> Nominal:
    """Nominal state ``x (+) dx`` (the injection of an update)."""
    n = len(dx)
    clone_p, clone_R, scale, bore = x.clone_p, x.clone_R, x.speed_scale, x.vo_bore
    vo_scale, drift = x.vo_scale, x.vo_drift
    if has_clone(n):
        clone_p, clone_R = x.clone_p + dx[_CP], so3_exp(dx[_CT]) @ x.clone_R
        bore, vo_scale = x.vo_bore + dx[VO_BORE], x.vo_scale + dx[VO_SCALE]
        drift = x.vo_drift + dx[VO_DRIFT]
    if has_speed_scale(n):
        scale = _scale(x) + dx[-1:]
    return Nominal(x.p + dx[_P], x.v + dx[_V], so3_exp(dx[_TH]) @ x.R, x.ba + dx[_BA],
                   x.bg + dx[_BG], x.mount + dx[_MT], clone_p, clone_R, bore, vo_scale,
                   drift, scale)
