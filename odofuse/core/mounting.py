"""The IMU's mounting in the car: the rotation ``R_car_imu``, given or estimated in motion.

Pure numpy/scipy: no files, no OpenCV, no Hydra.

Frames
------
* ``"car"``: x forward along the direction of travel, y left, z up when the car stands on
  a level road. It is the frame every odofuse track calls ``"imu"`` (KITTI's OXTS frame,
  which is also the frame of the ground truth and of ``T_cam0_imu``).
* The IMU's own axes: ``R_car_imu = Rz(yaw) Ry(pitch) Rx(roll)`` (KITTI order,
  :func:`odofuse.core.geometry.rot_from_rpy`) turns them into the car's, so a reading
  ``x_imu`` is ``R_car_imu @ x_imu`` in the car frame (:func:`to_car_frame`).

Estimate (``imu.mounting=estimate``, :func:`estimate_mounting`)
-------------------------------------------------------------------
1. The IMU's own attitude in the level frame, from GPS and IMU alone, with no assumption
   about the mounting: roll/pitch from the accelerometer at rest (or over the first
   ``level_window_s``) and a heading from the GPS course as the first guess, then, window
   by window of ``mount_window_s`` (each starting from the attitude and bias the previous
   one ended with), one least-squares fit of the GPS positions (:func:`fit_imu_attitude`)

       p_gps(t) - d(t) = p0 + v0 (t - t0) + 0.5 c (t - t0)^2 + dpsi (e_up x d(t)) - D(t) b,

   ``d`` the displacement integrated from that attitude, ``c = g (dtheta_y, -dtheta_x)``
   the leak of a tilt error, ``dpsi`` a heading error and ``D(t) = int int R_level_imu``
   the displacement of a horizontal accelerometer bias ``b`` (IMU frame). The heading is
   free: it is observed by the accelerations the GPS track shows, not by the course, so
   it is the IMU's heading even when the IMU is turned in the car. The attitude and bias
   are corrected and ``d`` re-integrated until the corrections vanish. Windows keep the
   dead reckoning inside each fit short (one fit over minutes of a MEMS IMU drifts).
2. Roll and pitch from gravity: the car's z axis is the mean up direction in the IMU
   frame (``R_level_imu^T e_up``) over the rest interval (the car stands on a level road),
   or, without one, over the samples that do not turn (``|w| < 0.02 rad/s``).
3. Yaw from the GPS course and the non-holonomic constraint: the car moves along its x
   axis, so x is the mean direction, in the IMU frame, of the fitted velocity
   ``R_level_imu^T v_level`` at speeds above ``mount_min_speed_mps`` (weighted by speed
   squared), made orthogonal to z.

Accuracy is set by the IMU's bias (a horizontal accelerometer bias ``b`` looks like a tilt
of ``b / g`` until the car turns) and by the GPS noise.

The car's own pitch and roll at rest are taken as zero: a car that stands pitched by
``e`` rad puts ``e`` into the mounting pitch (the direction of travel sees the same).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.geometry import rot_from_rpy, rpy_from_rot, so3_exp
from odofuse.core.strapdown import integrate_imu
from odofuse.core.types import GpsFixes, ImuSamples
from odofuse.errors import ConfigError, MissingDataError

__all__ = ["Mounting", "given_mounting", "to_car_frame", "fit_imu_attitude",
           "estimate_mounting"]

_E_UP = np.array([0.0, 0.0, 1.0])
_STILL_RADPS = 0.02


@dataclass(frozen=True)
class Mounting:
    """The IMU's rotation in the car frame, and how it was obtained.

    Attributes
    ----------
    rpy_rad : (3,) roll, pitch, yaw of ``R_car_imu`` (rad).
    method : ``"given"`` or ``"estimate"``.
    detail : what the estimate used.
    """

    rpy_rad: np.ndarray
    method: str = "given"
    detail: str = ""

    def __post_init__(self) -> None:
        rpy = np.array(self.rpy_rad, dtype=float).reshape(-1)
        if rpy.shape != (3,) or not np.all(np.isfinite(rpy)):
            raise ConfigError(f"imu mounting: need three finite angles, got {self.rpy_rad!r}")
        rpy.setflags(write=False)
        object.__setattr__(self, "rpy_rad", rpy)

    @property
    def R_car_imu(self) -> np.ndarray:
        """(3, 3) rotation from the IMU's axes to the car's."""
        return rot_from_rpy(*self.rpy_rad)[0]

    @property
    def is_identity(self) -> bool:
        return not np.any(self.rpy_rad)

    def record(self) -> dict[str, object]:
        """The run's record (``metrics.json`` ``info.imu_mounting``): degrees and method."""
        r, p, y = (float(np.degrees(a)) for a in self.rpy_rad)
        return {"roll_deg": r, "pitch_deg": p, "yaw_deg": y, "method": self.method,
                "detail": self.detail}


def given_mounting(rpy_deg: tuple[float, float, float] | np.ndarray) -> Mounting:
    """The mounting stated in the config (``imu.mount_rpy_deg``, degrees)."""
    return Mounting(np.radians(np.asarray(rpy_deg, dtype=float)), "given",
                    "imu.mount_rpy_deg (config)")


def to_car_frame(imu: ImuSamples, mounting: Mounting) -> ImuSamples:
    """The samples turned into the car frame (the same object for the identity)."""
    if mounting.is_identity:
        return imu
    R = mounting.R_car_imu
    return ImuSamples(imu.t_s, imu.accel_mps2 @ R.T, imu.gyro_radps @ R.T,
                      imu.records_per_sample)


def _cumtrapz(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    dt = np.diff(t).reshape((-1,) + (1,) * (y.ndim - 1))
    return np.concatenate([np.zeros((1,) + y.shape[1:]),
                           np.cumsum(0.5 * (y[1:] + y[:-1]) * dt, axis=0)])


@dataclass(frozen=True)
class ImuAttitudeFit:
    """Result of :func:`fit_imu_attitude` (level frame, at the IMU sample times).

    Attributes
    ----------
    R_level_imu : (N, 3, 3) attitude. v_level_mps : (N, 3) velocity.
    accel_bias_mps2 : (3,) accelerometer bias used (the given one plus the fitted horizontal
        part). n_fixes : fixes fitted. iterations : re-integrations.
    """

    R_level_imu: np.ndarray
    v_level_mps: np.ndarray
    accel_bias_mps2: np.ndarray
    n_fixes: int
    iterations: int


def fit_imu_attitude(
    imu: ImuSamples, gps: GpsFixes, R_level_imu0: np.ndarray, accel_bias_mps2: np.ndarray,
    gyro_bias_radps: np.ndarray, sigma_m: float, window_s: float, gravity_mps2: float = 9.81,
    tilt_prior_rad: float = 0.02, bias_prior_mps2: float = 0.2,
) -> ImuAttitudeFit:
    """The IMU's attitude, velocity and horizontal accelerometer bias fitted to GPS fixes.

    The linear model of the module docstring over the fixes in the first ``window_s``
    seconds (weights ``1 / sigma_m``; priors ``tilt_prior_rad`` on the total tilt
    correction, ``bias_prior_mps2`` on the total bias correction, none on the heading),
    iterated with re-integration until the corrections are below 1e-7 (at most 10 times).

    Parameters
    ----------
    imu : samples (IMU frame). gps : fixes, ENU (level frame).
    R_level_imu0 : (3, 3) attitude guess at the first sample.
    accel_bias_mps2, gyro_bias_radps : (3,) biases removed before integrating.
    sigma_m : per-axis noise of the fixes (m). window_s : seconds of fixes fitted.

    Raises
    ------
    MissingDataError : fewer than 8 fixes in the window.
    """
    g = float(gravity_mps2)
    t0 = float(imu.t_s[0])
    t_end = min(t0 + window_s, float(imu.t_s[-1]))
    sel = (gps.t_s >= t0 - 1e-9) & (gps.t_s <= t_end + 1e-9)
    n = int(sel.sum())
    if n < 8:
        raise MissingDataError(f"imu.mounting=estimate: {n} GPS fixes in the first "
                               f"{window_s} s (need 8; raise imu.mount_window_s)")
    in_win = imu.t_s <= t_end + 1e-9
    t = imu.t_s[in_win]
    f_raw, w = imu.accel_mps2[in_win], imu.gyro_radps[in_win] - gyro_bias_radps
    t_fix, z = gps.t_s[sel], gps.p_enu_m[sel, :2]
    tau = t_fix - t0
    sigma = max(float(sigma_m), 1e-3)
    s_c, s_b = g * tilt_prior_rad, bias_prior_mps2
    R0 = np.asarray(R_level_imu0, dtype=float).copy()
    b_a = np.asarray(accel_bias_mps2, dtype=float).copy()
    tilt, bias, v0 = np.zeros(2), np.zeros(2), np.zeros(3)
    it = 0
    while it < 10:
        it += 1
        R, v, d = integrate_imu(t, f_raw - b_a, w, R0, np.zeros(3), np.zeros(3), g,
                                records_per_sample=imu.records_per_sample)
        D = _cumtrapz(t, _cumtrapz(t, R))
        dk = np.stack([np.interp(t_fix, t, d[:, i]) for i in range(2)], axis=1)
        Dk = np.stack([[np.interp(t_fix, t, D[:, i, j]) for j in range(2)] for i in range(2)])
        A = np.zeros((2 * n + 4, 9))
        y = np.zeros(2 * n + 4)
        for axis, rows in enumerate((slice(0, n), slice(n, 2 * n))):
            c0 = 3 * axis
            A[rows, c0], A[rows, c0 + 1], A[rows, c0 + 2] = 1.0, tau, 0.5 * tau**2
            A[rows, 7], A[rows, 8] = -Dk[axis, 0], -Dk[axis, 1]
            y[rows] = z[:, axis] - dk[:, axis]
        A[:n, 6], A[n:2 * n, 6] = -dk[:, 1], dk[:, 0]
        A[:2 * n] /= sigma
        y[:2 * n] /= sigma
        # priors on the totals: c_E = g tilt_y, c_N = -g tilt_x; the bias
        A[2 * n, 2], y[2 * n] = 1.0 / s_c, -g * tilt[1] / s_c
        A[2 * n + 1, 5], y[2 * n + 1] = 1.0 / s_c, g * tilt[0] / s_c
        A[2 * n + 2, 7], y[2 * n + 2] = 1.0 / s_b, -bias[0] / s_b
        A[2 * n + 3, 8], y[2 * n + 3] = 1.0 / s_b, -bias[1] / s_b
        x, *_ = np.linalg.lstsq(A, y, rcond=None)
        d_tilt = np.array([-x[5] / g, x[2] / g])
        tilt, bias = tilt + d_tilt, bias + x[7:9]
        R0 = so3_exp(np.array([d_tilt[0], d_tilt[1], x[6]])) @ R0
        b_a = b_a + np.array([x[7], x[8], 0.0])
        v0 = np.array([x[1], x[4], 0.0])
        if max(np.abs(d_tilt).max(), abs(x[6]), np.abs(x[7:9]).max() / g) < 1e-7:
            break
    R, v, _ = integrate_imu(t, f_raw - b_a, w, R0, v0, np.zeros(3), g,
                            records_per_sample=imu.records_per_sample)
    return ImuAttitudeFit(R, v, b_a, n, it)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def estimate_mounting(
    imu: ImuSamples, gps: GpsFixes, rest: tuple[int, int] | None,
    accel_bias_mps2: np.ndarray, gyro_bias_radps: np.ndarray, sigma_m: float,
    window_s: float = 30.0, min_speed_mps: float = 2.0, gravity_mps2: float = 9.81,
    R_level_imu0: np.ndarray | None = None,
) -> Mounting:
    """``R_car_imu`` from the in-motion alignment (module docstring).

    Parameters
    ----------
    imu : samples in the IMU's own axes. gps : fixes, ENU (level frame).
    rest : the initial rest interval ``(0, i1)``, or None.
    accel_bias_mps2, gyro_bias_radps : (3,) biases from the rest interval (or zeros).
    sigma_m : per-axis noise of the fixes (m). window_s : seconds fitted.
    min_speed_mps : speed above which the direction of travel enters the yaw.
    R_level_imu0 : (3, 3) attitude guess at the first sample (levelling and course heading);
        None: level, heading 0 (the fit's heading is free).

    Raises
    ------
    MissingDataError : too few fixes, or the car never moves faster than ``min_speed_mps``.
    """
    R0 = np.eye(3) if R_level_imu0 is None else np.asarray(R_level_imu0, dtype=float)
    b_a = np.asarray(accel_bias_mps2, dtype=float)
    t_all = imu.t_s
    ups, dirs, still_all, n_fix, n_win = [], [], [], 0, 0
    i0 = 0
    while i0 < len(t_all) - 1:
        i1 = int(np.searchsorted(t_all, t_all[i0] + window_s + 1e-9, side="right"))
        part = ImuSamples(t_all[i0:i1], imu.accel_mps2[i0:i1], imu.gyro_radps[i0:i1],
                          imu.records_per_sample)
        try:
            fit = fit_imu_attitude(part, gps, R0, b_a, gyro_bias_radps, sigma_m, window_s,
                                   gravity_mps2)
        except MissingDataError:
            if n_win == 0:
                raise
            break
        R = fit.R_level_imu
        ups.append(R[:, 2, :])
        speed = np.hypot(fit.v_level_mps[:, 0], fit.v_level_mps[:, 1])
        v_imu = np.einsum("nji,nj->ni", R, fit.v_level_mps)
        moving = speed >= min_speed_mps
        dirs.append((v_imu[moving] * speed[moving, None]).sum(axis=0))
        still_all.append(np.linalg.norm(part.gyro_radps - gyro_bias_radps, axis=1) < _STILL_RADPS)
        n_fix, n_win = n_fix + fit.n_fixes, n_win + 1
        R0, b_a = R[-1], fit.accel_bias_mps2
        if i1 >= len(t_all) or t_all[-1] - t_all[i1 - 1] < 0.5 * window_s:
            break
        i0 = i1 - 1
    up_imu = np.concatenate(ups)
    m = len(up_imu)
    if rest is not None and rest[0] == 0 and rest[1] >= 2:
        still, how = np.arange(m) < rest[1], "rest interval"
    else:
        still, how = np.concatenate(still_all), "samples that do not turn"
        if not still.any():
            still, how = np.ones(m, bool), "all samples"
    z_car = _unit(up_imu[still].mean(axis=0))
    x_dir = np.sum(dirs, axis=0)
    if not np.any(x_dir):
        raise MissingDataError(f"imu.mounting=estimate: the car never moves faster than "
                               f"{min_speed_mps} m/s")
    x_car = _unit(x_dir - (x_dir @ z_car) * z_car)
    R_imu_car = np.stack([x_car, np.cross(z_car, x_car), z_car], axis=1)
    rpy = rpy_from_rot(R_imu_car.T)[0]
    detail = (f"in-motion alignment over {n_fix} fixes in {n_win} windows of {window_s:g} s:"
              f" roll/pitch from gravity over the {how}, yaw from the direction of travel"
              f" faster than {min_speed_mps:g} m/s")
    return Mounting(rpy, "estimate", detail)

