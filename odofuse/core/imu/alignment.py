"""The initial state of the dead reckoning: levelling, GPS heading, in-motion alignment.

Pure numpy: no files, no OpenCV, no Hydra.

Start (``ImuParams.init_source``)
---------------------------------
``"gps"`` (default, no ground truth): roll/pitch from accelerometer levelling (over the rest
interval, or, in motion, over the first ``level_window_s`` with the turn acceleration
``s w x e_x`` removed, ``s`` the GPS speed; a longitudinal acceleration is not removed and
leaves a pitch error of about ``(ds/dt) / g``); heading from the GPS course over ground at
the first fix that moves faster than ``min_speed_mps`` (fit over ``course_window_s``),
carried back to the first sample by the gyro; velocity zero when the IMU starts at rest,
otherwise, with position, a least-squares fit of ``p_gps(t) - d_imu(t) = p0 + v0 (t - t0)``
over the first ``gps_window_s`` seconds, where ``d_imu`` is the IMU displacement from rest
(so the vehicle's acceleration inside the window does not bias ``v0``). ``"ground_truth"``
(only when asked): pose from the ground-truth track, velocity from ``OxtsExtra.v_enu_mps`` or
from the ground-truth positions. ``"rest"``: zero position and velocity, levelled attitude, yaw 0.
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import rot_z, so3_exp
from odofuse.core.gnss import course_over_ground
from odofuse.core.imu.gps_motion import gps_heading, gps_noise_m
from odofuse.core.imu.params import ImuParams
from odofuse.core.imu.rest import level_attitude
from odofuse.core.imu.state import InitialState, integrate_from
from odofuse.core.strapdown import integrate_imu
from odofuse.core.types import GpsFixes, ImuSamples, Trajectory
from odofuse.errors import FusionError, MissingDataError

__all__ = ["align_in_motion", "initial_fixes", "initial_state"]


def _motion_compensated(
    imu: ImuSamples, gps: GpsFixes, n: int, f_mean: np.ndarray, b_g: np.ndarray,
    params: ImuParams,
) -> np.ndarray:
    """Mean gravity reaction over samples ``0 .. n-1`` for a car moving along its x axis.

    With the velocity along the body x axis (no side slip), the body-frame acceleration is
    ``ds/dt e_x + w x (s e_x) = (ds/dt, s w_z, -s w_y)``. The speed ``s`` is the GPS
    horizontal speed at the start (least-squares fit over ``course_window_s``); ``ds/dt`` is
    taken as zero (a longitudinal acceleration ``ds/dt`` leaves a pitch error of about
    ``ds/dt / g`` rad, which the later IMU-aided GPS fit cannot see).
    """
    _, v = course_over_ground(gps.t_s, gps.p_enu_m, params.course_window_s, 0.0)
    k = int(np.argmin(np.abs(gps.t_s - imu.t_s[0])))
    speed = float(np.hypot(v[k, 0], v[k, 1])) if np.isfinite(v[k, 0]) else 0.0
    w = (imu.gyro_radps[:n] - b_g).mean(axis=0)
    return f_mean - speed * np.array([0.0, w[2], -w[1]])


def align_in_motion(
    imu: ImuSamples, gps: GpsFixes, R_level_imu0: np.ndarray, accel_bias_mps2: np.ndarray,
    gyro_bias_radps: np.ndarray, params: ImuParams, yaw_sigma_rad: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, str] | None:
    """In-motion alignment: attitude, position and velocity at the first sample from GPS + IMU.

    A car that starts moving cannot be levelled on its accelerometer: the specific force is
    ``R^T (a + g e_up)`` and the acceleration ``a`` tilts the levelling by about ``|a| / g``
    (1 m/s^2: 6 deg, and dead reckoning then leaks ``g`` times that into the horizontal).
    The GPS track shows the acceleration. With ``d(t)`` the IMU displacement integrated from
    the attitude guess ``R_level_imu0`` at zero initial velocity, an attitude error
    ``R_true = exp(dtheta) R`` leaks ``dtheta x g e_up`` into the acceleration, a constant
    in the level frame (the gyro carries the error along), and a heading error ``dpsi``
    rotates ``d(t)``; so over the fixes of the first ``align_window_s`` (level frame, m, s)

        p_gps(t) - d(t) = p0 + v0 (t - t0) + 0.5 c (t - t0)^2 + dpsi (e_up x d(t)),
        c = g (dtheta_y, -dtheta_x)

    is linear in ``p0, v0`` (horizontal), ``c`` and ``dpsi``: the accelerometer minus the
    GPS-derived acceleration gives roll/pitch. It is solved by least squares with the
    fixes weighted by their noise (:func:`gps_noise_m`), a prior ``align_tilt_prior_rad`` on
    the total roll/pitch correction and ``yaw_sigma_rad`` on the heading correction (so a
    short or standing drive stays on the levelling and the course heading), the attitude
    corrected and ``d(t)`` re-integrated until the corrections vanish. The vertical
    position and velocity come from a straight-line fit of the heights.

    Parameters
    ----------
    imu : samples (IMU frame). gps : fixes, ENU about the first fix (level frame).
    R_level_imu0 : (3, 3) attitude guess (levelling and course heading).
    accel_bias_mps2, gyro_bias_radps : (3,) biases removed before integrating.
    params : ``align_window_s``, ``align_tilt_prior_rad``, gravity, integration.
    yaw_sigma_rad : std of the heading guess (None: 1 rad).

    Returns
    -------
    ``(R_level_imu, p_level_m (3,), v_level_mps (3,), yaw_sigma_rad, detail)``, or None
    when fewer than 8 fixes fall in the window.
    """
    g = params.gravity_mps2
    t0 = imu.t_s[0]
    after = gps.t_s[gps.t_s >= t0 - 1e-9]
    if len(after) == 0:
        return None
    t_end = min(float(after[0]) + params.align_window_s, float(imu.t_s[-1]))
    sel = (gps.t_s >= t0 - 1e-9) & (gps.t_s <= t_end + 1e-9)
    n = int(sel.sum())
    if n < 8:
        return None
    sigma = gps_noise_m(gps)
    sigma = max(sigma, 1e-3) if np.isfinite(sigma) else 1.0
    t_sel, z = gps.t_s[sel], gps.p_enu_m[sel]
    tau = t_sel - t0
    s_tilt = g * params.align_tilt_prior_rad
    s_yaw = 1.0 if yaw_sigma_rad is None else float(yaw_sigma_rad)
    R = np.asarray(R_level_imu0, dtype=float).copy()
    tilt, yaw = np.zeros(2), 0.0
    b_a, b_g = np.asarray(accel_bias_mps2, float), np.asarray(gyro_bias_radps, float)

    def solve(R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        _, _, d = integrate_imu(imu.t_s, imu.accel_mps2 - b_a, imu.gyro_radps - b_g, R,
                                np.zeros(3), np.zeros(3), g, params.integration,
                                imu.records_per_sample)
        dk = np.stack([np.interp(t_sel, imu.t_s, d[:, i]) for i in range(3)], axis=1)
        y = z - dk
        A = np.zeros((2 * n + 3, 7))
        b = np.zeros(2 * n + 3)
        ex, ey = slice(0, n), slice(n, 2 * n)  # east rows, north rows
        A[ex, 0], A[ex, 1], A[ex, 2], A[ex, 6] = 1.0, tau, 0.5 * tau**2, -dk[:, 1]
        A[ey, 3], A[ey, 4], A[ey, 5], A[ey, 6] = 1.0, tau, 0.5 * tau**2, dk[:, 0]
        b[:n], b[n:2 * n] = y[:, 0], y[:, 1]
        A[:2 * n] /= sigma
        b[:2 * n] /= sigma
        # priors on the totals: roll/pitch correction (as c) and heading correction
        A[2 * n, 2], b[2 * n] = 1.0 / s_tilt, -g * tilt[1] / s_tilt
        A[2 * n + 1, 5], b[2 * n + 1] = 1.0 / s_tilt, g * tilt[0] / s_tilt
        A[2 * n + 2, 6], b[2 * n + 2] = 1.0 / s_yaw, -yaw / s_yaw
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        return x, A, y

    for _ in range(6):
        x, _, _ = solve(R)
        d_tilt = np.array([-x[5] / g, x[2] / g])
        tilt, yaw = tilt + d_tilt, yaw + x[6]
        R = so3_exp(np.array([d_tilt[0], d_tilt[1], x[6]])) @ R
        if max(np.abs(d_tilt).max(), abs(x[6])) < 1e-6:
            break
    x, A, y = solve(R)
    cov = np.linalg.pinv(A.T @ A)
    yaw_sig = float(np.clip(np.sqrt(max(cov[6, 6], 0.0)), 2e-3, s_yaw))
    Az = np.stack([np.ones(n), tau], axis=1)
    cz, *_ = np.linalg.lstsq(Az, y[:, 2], rcond=None)
    p0 = np.array([x[0], x[3], cz[0]])
    v0 = np.array([x[1], x[4], cz[1]])
    detail = (f"in-motion alignment over {n} fixes ({t_end - t0:.1f} s): roll/pitch "
              f"correction {np.degrees(tilt[0]):+.2f}, {np.degrees(tilt[1]):+.2f} deg, heading "
              f"{np.degrees(yaw):+.2f} deg")
    return R, p0, v0, yaw_sig, detail


def _gps_position_velocity(
    imu: ImuSamples, gps: GpsFixes, d_imu_m: np.ndarray, at_rest: bool, window_s: float
) -> tuple[np.ndarray, np.ndarray, str]:
    """LS fit of ``p_gps - d_imu = p0 + v0 (t - t0)`` over the first ``window_s`` of fixes.

    The window starts at the first fix of the drive, which may come after its first frame
    (fixes of records the logger filled in are dropped): the fit then extrapolates back.
    """
    t0 = imu.t_s[0]
    after = gps.t_s[gps.t_s >= t0 - 1e-9]
    t_first = float(after[0]) if len(after) else float(t0)
    sel = (gps.t_s >= t0 - 1e-9) & (gps.t_s <= t_first + window_s + 1e-9)
    if sel.sum() < (1 if at_rest else 2):
        raise MissingDataError(
            f"imu.init_source=gps: {int(sel.sum())} GPS fixes in the first {window_s} s "
            "(raise imu.gps_window_s or choose another source)")
    t_sel = gps.t_s[sel]
    d = np.stack([np.interp(t_sel, imu.t_s, d_imu_m[:, i]) for i in range(3)], axis=1)
    y = gps.p_enu_m[sel] - d
    if at_rest:
        return y.mean(axis=0), np.zeros(3), f"position: mean of {len(y)} fixes; velocity 0"
    A = np.stack([np.ones(len(t_sel)), t_sel - t0], axis=1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return coef[0], coef[1], f"position, velocity: IMU-aided fit of {len(y)} fixes"


def initial_state(
    imu: ImuSamples,
    params: ImuParams,
    gps: GpsFixes | None = None,
    ground_truth: Trajectory | None = None,
    v_enu_mps: np.ndarray | None = None,
    rest: tuple[int, int] | None = None,
    accel_bias_mps2: np.ndarray | None = None,
    gyro_bias_radps: np.ndarray | None = None,
) -> InitialState:
    """Initial state from the source ``params.init_source`` (module docstring).

    Parameters
    ----------
    imu : IMU samples. params : the source and its windows.
    gps : fixes (ENU about the dataset's first fix) for ``"gps"``.
    ground_truth : ``T_level_imu`` track for ``"ground_truth"``. v_enu_mps : (N, 3) true
        velocity (``OxtsExtra.v_enu_mps``), first row used with ``"ground_truth"``.
    rest : initial rest interval ``(0, i1)`` if known: levelling over it and zero velocity.
    accel_bias_mps2, gyro_bias_radps : biases removed before the auxiliary integration.

    Raises
    ------
    MissingDataError : the chosen source's data were not given.
    """
    b_a = np.zeros(3) if accel_bias_mps2 is None else np.asarray(accel_bias_mps2, dtype=float)
    b_g = np.zeros(3) if gyro_bias_radps is None else np.asarray(gyro_bias_radps, dtype=float)
    src = params.init_source
    if src == "ground_truth":
        return _ground_truth_state(imu, ground_truth, v_enu_mps)
    at_rest = rest is not None and rest[0] == 0
    if src == "gps" and (gps is None or len(gps) == 0):
        raise MissingDataError("imu.init_source=gps needs GPS fixes (none given)")
    if at_rest:
        assert rest is not None  # at_rest says so
        f_level, how = imu.accel_mps2[rest[0]:rest[1]].mean(axis=0) - b_a, "rest interval"
    else:
        n = max(1, int(np.searchsorted(imu.t_s - imu.t_s[0], params.level_window_s, "right")))
        f_level, how = imu.accel_mps2[:n].mean(axis=0) - b_a, f"first {params.level_window_s} s"
        if src == "gps":
            assert gps is not None  # checked above
            f_level, how = _motion_compensated(imu, gps, n, f_level, b_g, params), how + (
                ", turn (centripetal) acceleration from GPS speed x gyro removed")
    if params.level:
        R_lev = level_attitude(f_level)
        detail = f"roll/pitch: accelerometer levelling over the {how}"
    else:
        R_lev, detail = np.eye(3), "roll/pitch: assumed zero (imu.level=false)"
    if src == "rest":
        return InitialState(np.zeros(3), np.zeros(3), R_lev, "rest", detail + "; p, v zero, yaw 0")
    assert gps is not None  # src is "gps": checked above
    zero = InitialState(np.zeros(3), np.zeros(3), R_lev, "gps")
    R_rel, _, _ = integrate_from(imu, zero, b_a, b_g, params)
    yaw0, yaw_sigma, how_yaw, t_heading = gps_heading(imu, gps, R_rel, params)
    R0 = rot_z(yaw0)[0] @ R_lev
    aligned = None
    if params.motion_align and not at_rest and params.level:
        aligned = align_in_motion(imu, gps, R0, b_a, b_g, params, yaw_sigma)
    if aligned is not None:
        R0, p0, v0, yaw_sigma, how_pv = aligned
        t_pv = min(_first_fix_s(imu, gps) + params.align_window_s, float(imu.t_s[-1]))
    else:
        _, _, d = integrate_from(imu, InitialState(np.zeros(3), np.zeros(3), R0, "gps"), b_a, b_g,
                             params)
        p0, v0, how_pv = _gps_position_velocity(imu, gps, d, at_rest, params.gps_window_s)
        t_pv = _first_fix_s(imu, gps) + params.gps_window_s
    t_used = min(max(t_heading, t_pv), float(gps.t_s[-1]))
    return InitialState(p0, v0, R0, "gps", f"{detail}; {how_yaw}; {how_pv}", yaw_sigma,
                        gps_used_s=max(0.0, t_used - float(imu.t_s[0])))


def initial_fixes(imu: ImuSamples, gps: GpsFixes, window_s: float) -> GpsFixes:
    """The fixes of the first ``window_s`` seconds, from the first fix at or after the first
    IMU sample, and none after (the fixes the initial state of a model without GPS may use,
    ``imu.align_window_s``; its :attr:`InitialState.gps_used_s` is then at most that)."""
    keep = gps.t_s <= _first_fix_s(imu, gps) + window_s + 1e-9
    return gps if bool(keep.all()) else gps.slice(keep)


def _first_fix_s(imu: ImuSamples, gps: GpsFixes) -> float:
    """Time of the first fix at or after the first IMU sample (s; the first sample's
    time when there is none)."""
    after = gps.t_s[gps.t_s >= imu.t_s[0] - 1e-9]
    return float(after[0]) if len(after) else float(imu.t_s[0])


def _ground_truth_state(
    imu: ImuSamples, gt: Trajectory | None, v_enu_mps: np.ndarray | None
) -> InitialState:
    if gt is None:
        raise MissingDataError("imu.init_source=ground_truth needs the ground-truth track")
    if (gt.world, gt.body) != ("level", "imu"):
        raise FusionError(f"ground truth is T_{gt.world}_{gt.body}, expected T_level_imu")
    j = int(np.argmin(np.abs(gt.t_s - imu.t_s[0])))
    if v_enu_mps is not None:
        v0, how = np.asarray(v_enu_mps, dtype=float)[j], "velocity: OXTS v_enu"
    elif len(gt) > j + 1:
        dp = gt.p_world_m[j + 1] - gt.p_world_m[j]
        v0, how = dp / (gt.t_s[j + 1] - gt.t_s[j]), "velocity: ground-truth difference"
    else:
        raise MissingDataError("imu.init_source=ground_truth: cannot get a velocity")
    T = gt.T_world_body[j]
    return InitialState(T[:3, 3], v0, T[:3, :3], "ground_truth", f"pose: ground truth; {how}")
