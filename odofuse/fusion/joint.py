"""odofuse's default estimator: one joint error-state Kalman filter (ESKF).

Why an error-state EKF and not a particle filter: the state that matters for a car
(position, velocity, attitude, two IMU biases: 15 dimensions) is far too large for a
particle filter to cover at 10 Hz in numpy, while the errors stay small and nearly
Gaussian once the filter has converged, which is exactly the regime where the ESKF is
the standard of inertial navigation (Sola 2017, "Quaternion kinematics for the error-state
Kalman filter"). Heavy-tailed GPS errors, the case where a particle filter would help, are
handled by chi-square innovation gating.

State (nominal): ``p_level_m`` (3), ``v_level_mps`` (3), ``R_level_imu`` (3x3),
``accel_bias_mps2`` (3), ``gyro_bias_radps`` (3), ``mount_rad`` (2: pitch and yaw of the
vehicle's direction of travel in the IMU frame). Error state (17): ``[dp, dv, dtheta, dba,
dbg, dmount]`` with the attitude error in the level frame, ``R_true = exp(dtheta) R``.

- Predict with the IMU (specific force includes gravity; ``a_level = R (f - b_a) + g``),
  trapezoid over the two samples bounding each frame interval. Without an IMU the
  model becomes constant velocity / constant attitude with large process noise.
- Vision: the relative pose of the IMU between frames is a measurement of the motion
  between a clone of the previous pose (stochastic cloning, 6 extra error states) and the
  current pose, with per-step sigmas from ``sigmas["vision"]``.
- GPS: position update with the per-axis ``sigmas["gps"].position_m``, rejected when the
  squared Mahalanobis distance of the innovation exceeds the chi-square quantile
  ``gps_gate_prob``; after ``gps_max_rejects`` consecutive rejections the next fix is
  accepted (the filter, not the GPS, is then the likely culprit, e.g. after an outage).
- Vehicle constraints: non-holonomic pseudo-measurements (lateral and vertical velocity of
  the vehicle near zero; the vehicle frame is the IMU frame turned by the mounting angles,
  of which only the pitch is estimated by default. It matters: on KITTI drive 0020 the
  IMU's body-up velocity is 0.14 m/s at speed, and a vertical constraint without the
  mounting pitch tilts the attitude and leaks gravity into the forward acceleration) and
  zero-velocity updates when standing. With the vertical constraint a pitch error shows
  up as a climb rate that GPS altitude sees, which keeps the along-track drift small in
  GPS outages.

- Gap-filled records: inertial samples the logger flagged as filled in
  (``inputs.imu_filled``, from the OXTS modes ``-1``), or that are exact linear
  interpolations of their neighbours (:func:`odofuse.fusion.inputs.gapfilled_imu_samples`;
  KITTI OXTS records 0-12 of drive 0020 = frames 0-12 of sequence 06; the figures below
  were measured before the flags were read) measure nothing: intervals touching them
  are propagated with the constant-velocity model (VO, when fused, then carries the
  motion), and GPS fixes stamped on them are skipped (same OXTS record). On KITTI 06
  frames 0-50 this alone takes vision+IMU from 0.92 to 0.24 m (VO alone 0.23 m): the
  filled gyro turns 28 mrad that the car did not.
- Smoothing: the output is a Rauch-Tung-Striebel smoother over the error state (the
  filter's posteriors, before each pose cloning, and its predictions; the cloning is a
  linear map folded into the transition); the forward track is kept in
  ``info["T_level_imu_filtered"]``. Without GPS the forward filter's track depends on the
  initial attitude, which the IMU corrects later (KITTI 06 vision+IMU, seeds 0-3 of the
  GPS that makes the initial state: 0.22-0.33 m); smoothed it does not (0.27 m on every
  seed, and 0.15 vs VO's 0.19 m over frames 13-50, the records that are not gap fills;
  synthetic drive 0.145 vs 0.18 m). ``smooth_without_gps=False`` outputs the forward
  filter when no GPS is fused.
- Initial position prior: the GPS sigma, at least ``init_pos_floor_m`` (the initial
  position is a fit over fixes, not one fix: with RTK-grade sigmas a tight prior gated
  out every fix once that fit was off).

Ablation on drive 0020, IMU + GPS 1.5 m/axis, seeds 0-5, mean 2-D RMSE (all frames /
inside a [40, 60] s outage), forward filter: default 0.45 / 1.58 m; lateral constraint
only 0.47 / 1.95; vertical constraint without mounting pitch 0.68 / 4.14; no constraints
0.55 / 2.58 (measured before the gap-fill handling). With the smoother (default): 0.20 /
0.41 m (seed 0: 0.26 / 0.31 m; the smoother uses the fixes after the outage).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from odofuse.core.geometry import make_T, so3_exp, so3_log
from odofuse.core.types import Trajectory
from odofuse.errors import FusionError
from odofuse.fusion.inputs import FusionInputs, FusionResult, align_gps, gapfilled_imu_samples

__all__ = ["JointParams", "run_joint"]

_P, _V, _TH, _BA, _BG = (slice(3 * i, 3 * i + 3) for i in range(5))
_MT = slice(15, 17)  # mounting pitch, yaw of the vehicle frame in the IMU frame (rad)
_CP, _CT = slice(17, 20), slice(20, 23)  # clone of the previous position, attitude
_N_BASE, _N_CLONE = 17, 23


@dataclass(frozen=True)
class JointParams:
    """Settings of the joint ESKF (units in the names; noise densities per sqrt(s)).

    Attributes
    ----------
    gravity_mps2 : magnitude of gravity (level frame, -z).
    accel_noise_mps2, gyro_noise_radps : white noise of the IMU samples as used at 10 Hz
        (velocity / angle random walk: ``Q = sigma^2 dt``).
    accel_bias_rw_mps2, gyro_bias_rw_radps : bias random walks.
    init_accel_bias_sigma_mps2, init_gyro_bias_sigma_radps : initial bias stds.
        Defaults (noise 0.05 m/s^2, 0.0003 rad/s; biases not estimated) were tuned on KITTI
        2011_09_30_drive_0020 (IMU+GPS, seeds 0-5): KITTI's OXTS outputs are already
        bias-compensated by the RT3003's own filter, and estimating biases from 1.5 m GPS
        made the GPS-outage drift worse. Give non-zero bias stds for a raw IMU.
    vo_accel_bias_sigma_mps2, vo_gyro_bias_sigma_radps : initial bias stds (at least) when
        VO is fused: its relative poses make the biases observable, and a raw IMU (the
        synthetic drive: 0.05 m/s^2, 5e-4 rad/s) needs them (synthetic vision+IMU 0.48 ->
        0.18 m; KITTI 06 vision+IMU 0.24 -> 0.22 m). Set 0 to keep the biases fixed.
    init_pos_sigma_m : initial position std; None uses the GPS sigma, at least
        ``init_pos_floor_m``.
    init_vel_sigma_mps, init_rollpitch_sigma_rad, init_yaw_sigma_rad : initial stds.
    no_gps_yaw_sigma_rad : cap on the initial yaw std when GPS is not used.
    nhc, nhc_lateral_sigma_mps, nhc_vertical_sigma_mps : non-holonomic constraint on the
        vehicle-frame lateral (and, when its sigma is not None, vertical) velocity.
    init_mount_pitch_sigma_rad, init_mount_yaw_sigma_rad, mount_rw_rad : prior stds and
        random walk (per sqrt(s)) of the two mounting angles; a zero prior std keeps that
        angle at zero. The yaw one is off by default: it trades off against the heading
        while the car drives straight, and GPS cannot tell them apart.
    zupt, zupt_sigma_mps, zupt_gyro_radps, zupt_accel_mps2, zupt_max_speed_mps :
        zero-velocity updates when ``|gyro| < zupt_gyro_radps``, ``| |f| - g | <
        zupt_accel_mps2`` and the filter's speed is below ``zupt_max_speed_mps`` (a quiet
        IMU alone cannot tell standing from cruising).
    gyro_end_weight, accel_end_weight : weight of the sample at the end of a frame interval
        (0.5 = trapezoid, 1.0 = end sample). On KITTI drive 0020 the OXTS yaw increments
        match the end-of-interval gyro sample best, yet the trapezoid gave the lower
        position error (0.44 vs 0.45 m; outage 1.66 vs 2.22 m, seeds 0-5), so it is kept.
    gps_gate_prob : chi-square gate probability (3 dof); 1.0 disables gating.
    gps_max_rejects : consecutive rejections after which a fix is accepted anyway.
    gps_vertical_factor : vertical GPS sigma = factor * horizontal sigma.
    cv_accel_sigma_mps2, cv_gyro_sigma_radps : process noise of the IMU-free model (also
        used over gap-filled IMU intervals).
    init_pos_floor_m : lower bound of the initial position std when it derives from the
        GPS sigma.
    skip_gapfilled_imu, skip_gapfilled_gps : ignore gap-filled inertial records and the
        GPS fixes stamped on them.
    smoother, smooth_without_gps : output the RTS-smoothed track (with GPS; and without
        GPS unless ``smooth_without_gps`` is False).
    """

    gravity_mps2: float = 9.81
    accel_noise_mps2: float = 0.05
    gyro_noise_radps: float = 0.0003
    accel_bias_rw_mps2: float = 0.0
    gyro_bias_rw_radps: float = 0.0
    init_pos_sigma_m: float | None = None
    init_pos_floor_m: float = 1.0
    init_vel_sigma_mps: float = 1.0
    init_rollpitch_sigma_rad: float = 0.03
    init_yaw_sigma_rad: float = 0.1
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
    gps_gate_prob: float = 0.9999
    gps_max_rejects: int = 10
    gps_vertical_factor: float = 1.5
    cv_accel_sigma_mps2: float = 2.0
    cv_gyro_sigma_radps: float = 0.2
    skip_gapfilled_imu: bool = True
    skip_gapfilled_gps: bool = True
    smoother: bool = True
    smooth_without_gps: bool = True

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if isinstance(value, float) and not (np.isfinite(value) and value >= 0):
                raise FusionError(f"JointParams.{name}: must be finite and >= 0, got {value}")
        if not 0.0 < self.gps_gate_prob <= 1.0:
            raise FusionError(f"JointParams.gps_gate_prob: must be in (0, 1], got "
                              f"{self.gps_gate_prob}")


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class _Eskf:
    """Nominal state + error covariance (17, or 23 with the pose clone)."""

    def __init__(self, inputs: FusionInputs, params: JointParams, gps_sigma_m: float | None,
                 use_vo: bool) -> None:
        self.prm = params
        self.p = np.asarray(inputs.init.p_level_m, float).copy()
        self.v = np.asarray(inputs.init.v_level_mps, float).copy()
        self.R = np.asarray(inputs.init.R_level_imu, float).copy()
        self.ba = np.zeros(3)
        self.bg = np.zeros(3)
        self.g = np.array([0.0, 0.0, -params.gravity_mps2])
        self.mount = np.zeros(2)
        self.n = _N_CLONE if use_vo else _N_BASE
        pos0 = params.init_pos_sigma_m
        if pos0 is None:
            # The initial position is a fit over the first fixes (or the origin): it is
            # not one fix, and a prior as tight as a cm-level GPS would gate out every
            # fix once the fit is off (KITTI 06: fixes of gap-filled records).
            pos0 = max(gps_sigma_m if gps_sigma_m is not None else 0.0,
                       params.init_pos_floor_m)
        rp, yaw = params.init_rollpitch_sigma_rad, params.init_yaw_sigma_rad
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
        d = np.concatenate([np.full(3, pos0), np.full(3, params.init_vel_sigma_mps),
                            [rp, rp, yaw], np.full(3, ba0), np.full(3, bg0),
                            [params.init_mount_pitch_sigma_rad,
                             params.init_mount_yaw_sigma_rad]])
        self.q_mount = np.where(d[15:17] > 0, params.mount_rw_rad**2, 0.0)
        self.P = np.zeros((self.n, self.n))
        self.P[:_N_BASE, :_N_BASE] = np.diag(d**2)
        self.clone_p, self.clone_R = self.p.copy(), self.R.copy()
        if use_vo:
            self._clone()

    # -- propagation -------------------------------------------------------------------
    def propagate_imu(self, f0: np.ndarray, f1: np.ndarray, w0: np.ndarray, w1: np.ndarray,
                      dt: float) -> None:
        """Trapezoid step between samples (f0, w0) and (f1, w1), ``dt`` seconds apart."""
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
        F_vth = -_skew(a - self.g) * dt
        F[_V, _TH] = F_vth
        F[_P, _TH] = 0.5 * F_vth * dt
        F[_V, _BA] = -Rm * dt
        F[_P, _BA] = -0.5 * Rm * dt * dt
        F[_TH, _BG] = -Rm * dt
        q = np.zeros(self.n)
        q[_V] = prm.accel_noise_mps2**2 * dt
        q[_TH] = prm.gyro_noise_radps**2 * dt
        q[_BA] = prm.accel_bias_rw_mps2**2 * dt
        q[_BG] = prm.gyro_bias_rw_radps**2 * dt
        q[_MT] = self.q_mount * dt
        self.R = R1
        self.F = F
        self.P = F @ self.P @ F.T + np.diag(q)

    def propagate_cv(self, dt: float) -> None:
        """Constant velocity, constant attitude (no IMU)."""
        prm = self.prm
        self.p = self.p + self.v * dt
        F = np.eye(self.n)
        F[_P, _V] = np.eye(3) * dt
        q = np.zeros(self.n)
        q[_P] = (prm.cv_accel_sigma_mps2 * dt * dt / 2) ** 2
        q[_V] = prm.cv_accel_sigma_mps2**2 * dt
        q[_TH] = prm.cv_gyro_sigma_radps**2 * dt
        q[_BA] = prm.accel_bias_rw_mps2**2 * dt
        q[_BG] = prm.gyro_bias_rw_radps**2 * dt
        q[_MT] = self.q_mount * dt
        self.F = F
        self.P = F @ self.P @ F.T + np.diag(q)

    # -- updates -----------------------------------------------------------------------
    def update(self, r: np.ndarray, H: np.ndarray, Rm: np.ndarray, gate: float | None = None
               ) -> tuple[bool, float]:
        """Kalman update with residual ``r``; returns (applied, squared Mahalanobis)."""
        PHt = self.P @ H.T
        S = H @ PHt + Rm
        d2 = float(r @ np.linalg.solve(S, r))
        if gate is not None and d2 > gate:
            return False, d2
        K = np.linalg.solve(S, PHt.T).T
        dx = K @ r
        I_KH = np.eye(self.n) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ Rm @ K.T
        self._inject(dx)
        return True, d2

    def _inject(self, dx: np.ndarray) -> None:
        self.p = self.p + dx[_P]
        self.v = self.v + dx[_V]
        self.R = so3_exp(dx[_TH]) @ self.R
        self.ba = self.ba + dx[_BA]
        self.bg = self.bg + dx[_BG]
        self.mount = self.mount + dx[_MT]
        if self.n == _N_CLONE:
            self.clone_p = self.clone_p + dx[_CP]
            self.clone_R = so3_exp(dx[_CT]) @ self.clone_R

    def nominal(self) -> tuple[np.ndarray, ...]:
        """Copy of the nominal state ``(p, v, R, ba, bg, mount, clone_p, clone_R)``."""
        return (self.p.copy(), self.v.copy(), self.R.copy(), self.ba.copy(), self.bg.copy(),
                self.mount.copy(), self.clone_p.copy(), self.clone_R.copy())

    def _clone(self) -> None:
        """Copy the current pose (and its covariance) into the clone slots."""
        self.clone_p, self.clone_R = self.p.copy(), self.R.copy()
        J = np.eye(self.n)
        J[_CP] = 0.0
        J[_CT] = 0.0
        J[_CP, _P] = np.eye(3)
        J[_CT, _TH] = np.eye(3)
        self.J = J
        self.P = J @ self.P @ J.T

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
        H[:, _TH] = J @ Rt @ _skew(self.v)
        H[0, 16] = -vb[0]
        H[1, 15] = vb[0]
        self.update(-h[rows], H[rows], np.diag(sig**2))

    def update_zupt(self) -> None:
        H = np.zeros((3, self.n))
        H[:, _V] = np.eye(3)
        self.update(-self.v, H, np.eye(3) * self.prm.zupt_sigma_mps**2)

    def update_vo(self, T_rel: np.ndarray, sigma_pos_m: float, sigma_rot_rad: float) -> None:
        """Relative pose ``T_imuprev_imucurr`` between the clone and the current pose."""
        Rc_t = self.clone_R.T
        dp = self.p - self.clone_p
        r_t = T_rel[:3, 3] - Rc_t @ dp
        R_rel = Rc_t @ self.R
        r_R = so3_log(R_rel.T @ T_rel[:3, :3])
        H = np.zeros((6, self.n))
        H[:3, _P] = Rc_t
        H[:3, _CP] = -Rc_t
        H[:3, _CT] = Rc_t @ _skew(dp)
        R1t = self.R.T
        H[3:, _TH] = R1t
        H[3:, _CT] = -R1t
        noise = np.diag(np.r_[np.full(3, sigma_pos_m**2), np.full(3, sigma_rot_rad**2)])
        self.update(np.r_[r_t, r_R], H, noise)


def _boxminus(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...], n: int) -> np.ndarray:
    """Error state ``dx`` with ``a = b (+) dx`` (attitude errors in the level frame)."""
    dx = np.zeros(n)
    dx[_P], dx[_V] = a[0] - b[0], a[1] - b[1]
    dx[_TH] = so3_log(a[2] @ b[2].T)
    dx[_BA], dx[_BG], dx[_MT] = a[3] - b[3], a[4] - b[4], a[5] - b[5]
    if n == _N_CLONE:
        dx[_CP], dx[_CT] = a[6] - b[6], so3_log(a[7] @ b[7].T)
    return dx


def _boxplus(x: tuple[np.ndarray, ...], dx: np.ndarray) -> tuple[np.ndarray, ...]:
    """Nominal state ``x (+) dx`` (the injection of :meth:`_Eskf._inject`)."""
    out = [x[0] + dx[_P], x[1] + dx[_V], so3_exp(dx[_TH]) @ x[2], x[3] + dx[_BA],
           x[4] + dx[_BG], x[5] + dx[_MT], x[6], x[7]]
    if len(dx) == _N_CLONE:
        out[6], out[7] = x[6] + dx[_CP], so3_exp(dx[_CT]) @ x[7]
    return tuple(out)


def _rts_smooth(x_f: list, P_f: list, x_p: list, P_p: list, F: list
                ) -> tuple[list, list]:
    """Rauch-Tung-Striebel smoothing of the error-state filter's output.

    ``x_f[k], P_f[k]``: filtered nominal state and covariance at frame k (after all updates,
    before the pose clone); ``x_p[k], P_p[k], F[k]`` (k >= 1): the prediction from frame k-1
    (before frame k's updates) and its transition matrix, the propagation times the
    cloning of frame k-1 (a linear map, ``clone := pose``). The smoothed error at k is
    ``G_k (x_s[k+1] (-) x_p[k+1])`` with the gain ``G_k = P_f[k] F[k+1]^T P_p[k+1]^-1``
    (pseudo-inverse on the states that carry variance: fixed biases have none).
    """
    n = len(x_f)
    x_s, P_s = list(x_f), list(P_f)
    dim = P_f[0].shape[0]
    for k in range(n - 2, -1, -1):
        Pp = P_p[k + 1]
        act = np.diag(Pp) > 0.0
        C = P_f[k] @ F[k + 1].T
        G = np.zeros((dim, dim))
        sub = Pp[np.ix_(act, act)]
        G[:, act] = np.linalg.lstsq(sub, C[:, act].T, rcond=1e-14)[0].T
        dx = G @ _boxminus(x_s[k + 1], x_p[k + 1], dim)
        x_s[k] = _boxplus(x_f[k], dx)
        P = P_f[k] + G @ (P_s[k + 1] - Pp) @ G.T
        P_s[k] = 0.5 * (P + P.T)
    return x_s, P_s


def _stamped(t_s: np.ndarray, t_fix_s: np.ndarray, tol_s: float = 1e-3) -> np.ndarray:
    """(N,) bool: frames ``t_s`` that carry a fix stamped within ``tol_s`` of the frame."""
    t_fix_s = np.sort(np.asarray(t_fix_s, float))
    if len(t_fix_s) == 0:
        return np.zeros(len(t_s), bool)
    i = np.clip(np.searchsorted(t_fix_s, t_s), 1, max(len(t_fix_s) - 1, 1))
    near = np.minimum(np.abs(t_fix_s[i - 1] - t_s), np.abs(t_fix_s[np.minimum(i, len(t_fix_s) - 1)]
                                                             - t_s))
    return near <= tol_s


def _stationary(f: np.ndarray, w: np.ndarray, speed_mps: float, params: JointParams) -> bool:
    return bool(speed_mps < params.zupt_max_speed_mps
                and np.linalg.norm(w) < params.zupt_gyro_radps
                and abs(np.linalg.norm(f) - params.gravity_mps2) < params.zupt_accel_mps2)


def _sigma_or(inputs: FusionInputs, sensor: str, attr: str, what: str) -> float:
    value = getattr(inputs.sigma(sensor), attr, None)
    if value is None or not np.isfinite(value) or value <= 0:
        raise FusionError(f"run_joint: sigmas[{sensor!r}].{attr} must be > 0 for {what}, "
                          f"got {value}")
    return float(value)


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
    sensors : subset of {"imu", "vision", "gps"}; None uses every sensor present.
    rng : unused (the filter is deterministic); accepted for a uniform estimator API.

    Returns
    -------
    FusionResult with ``T_level_imu`` per frame, ``spread_m = sqrt(trace(P_pos))`` and
    ``info`` holding the GPS gating statistics, velocities and biases.
    """
    del rng
    params = params or JointParams()
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    missing = sensors - inputs.available()
    if missing:
        raise FusionError(f"run_joint: sensors {sorted(missing)} requested but absent from inputs")
    use_imu = "imu" in sensors and inputs.imu is not None
    if "imu" in sensors and inputs.imu is None:
        raise FusionError("run_joint: the joint filter needs raw IMU samples (inputs.imu)")
    use_vo, use_gps = "vision" in sensors, "gps" in sensors
    t0 = time.perf_counter()
    gps_sigma = _sigma_or(inputs, "gps", "position_m", "GPS updates") if use_gps else None
    if use_vo:
        vo_pos = _sigma_or(inputs, "vision", "position_m", "VO updates")
        vo_rot = _sigma_or(inputs, "vision", "orientation_rad", "VO updates")
        vo_T = inputs.vo_T_imuprev_imucurr()
    z_gps = align_gps(inputs.t_s, inputs.gps) if use_gps else None
    gate = None if params.gps_gate_prob >= 1.0 else float(chi2.ppf(params.gps_gate_prob, 3))
    f = inputs.imu.accel_mps2 if use_imu else None
    w = inputs.imu.gyro_radps if use_imu else None
    kf = _Eskf(inputs, params, gps_sigma, use_vo)
    n = inputs.n
    T = np.empty((n, 4, 4))
    v_out, ba_out, bg_out = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    mount_out = np.empty((n, 2))
    spread = np.empty(n)
    rejected, streak, n_zupt, d2_all = 0, 0, 0, []
    gps_sig = None if gps_sigma is None else gps_sigma * np.array(
        [1.0, 1.0, params.gps_vertical_factor])
    detected = np.zeros(n, bool)
    if use_imu:
        detected = gapfilled_imu_samples(inputs.imu)
        if inputs.imu_filled is not None:
            detected = detected | inputs.imu_filled
    gapfilled = detected if params.skip_gapfilled_imu else np.zeros(n, bool)
    # A GPS fix stamped with a gap-filled inertial record is part of the same filled
    # record of an integrated GNSS/INS (KITTI OXTS): it measures nothing either.
    gps_gapfilled = np.zeros(n, bool)
    if use_gps and use_imu and params.skip_gapfilled_gps:
        gps_gapfilled = detected & _stamped(inputs.t_s, inputs.gps.t_s)
    # Rauch-Tung-Striebel pass over the whole drive (see the module docstring).
    smooth = params.smoother and (use_gps or params.smooth_without_gps)
    x_f, P_f, x_p, P_p, F_p = [], [], [None], [None], [None]
    J_prev = np.eye(kf.n)  # the pose cloning, a linear map applied after each frame
    for k in range(n):
        if k > 0:
            dt = float(inputs.t_s[k] - inputs.t_s[k - 1])
            if use_imu and not (gapfilled[k - 1] or gapfilled[k]):
                kf.propagate_imu(f[k - 1], f[k], w[k - 1], w[k], dt)
            else:
                kf.propagate_cv(dt)
            if smooth:
                x_p.append(kf.nominal())
                P_p.append(kf.P.copy())
                F_p.append(kf.F @ J_prev)
            if use_vo and not inputs.vo_failed[k - 1]:
                kf.update_vo(vo_T[k - 1], vo_pos, vo_rot)
        if (use_imu and params.zupt and not gapfilled[k]
                and _stationary(f[k], w[k], float(np.linalg.norm(kf.v)), params)):
            kf.update_zupt()
            n_zupt += 1
        elif params.nhc and (use_imu or use_vo):
            kf.update_nhc()
        if use_gps and np.all(np.isfinite(z_gps[k])) and not gps_gapfilled[k]:
            ok, d2 = kf.update_position(z_gps[k], gps_sig,
                                        gate if streak < params.gps_max_rejects else None)
            d2_all.append(d2)
            rejected += int(not ok)
            streak = 0 if ok else streak + 1
        if smooth:
            x_f.append(kf.nominal())
            P_f.append(kf.P.copy())
        if use_vo:
            kf._clone()
            J_prev = kf.J
        T[k] = make_T(kf.R, kf.p)
        v_out[k], ba_out[k], bg_out[k] = kf.v, kf.ba, kf.bg
        mount_out[k] = kf.mount
        spread[k] = np.sqrt(np.trace(kf.P[_P, _P]))
    filtered_T, filtered_spread = T.copy(), spread.copy()
    if smooth:
        x_s, P_s = _rts_smooth(x_f, P_f, x_p, P_p, F_p)
        for k, (x, P) in enumerate(zip(x_s, P_s)):
            T[k] = make_T(x[2], x[0])
            v_out[k], ba_out[k], bg_out[k], mount_out[k] = x[1], x[3], x[4], x[5]
            spread[k] = np.sqrt(max(float(np.trace(P[_P, _P])), 0.0))
    info = {
        "estimator": "joint",
        "sensors": sorted(sensors),
        "v_level_mps": v_out,
        "accel_bias_mps2": ba_out,
        "gyro_bias_radps": bg_out,
        "mount_pitch_yaw_rad": mount_out,
        "gps_mahalanobis2": np.asarray(d2_all),
        "n_zupt": n_zupt,
        "motion_model": "imu" if use_imu else "constant_velocity",
        "imu_gapfilled": gapfilled,
        "gps_gapfilled": gps_gapfilled,
        "smoothed": smooth,
        "T_level_imu_filtered": filtered_T,
        "spread_filtered_m": filtered_spread,
        "seconds": time.perf_counter() - t0,
    }
    traj = Trajectory(inputs.t_s, T, world="level", body="imu")
    return FusionResult(traj, spread, n_gps_rejected=rejected, info=info)
