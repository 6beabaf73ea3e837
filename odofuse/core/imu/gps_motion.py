"""What the GPS track says about the motion: speed, fix noise and the heading at the start.

Pure numpy: no files, no OpenCV, no Hydra. Fixes are ENU (m) about the dataset's first fix
(the level frame).
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import circular_mean, rpy_from_rot, wrap_angle
from odofuse.core.gnss import course_over_ground, slope_noise_gain
from odofuse.core.imu._windows import window_mean_1d
from odofuse.core.imu.params import ImuParams
from odofuse.core.types import GpsFixes, ImuSamples

__all__ = ["COURSE_MIN_SPEED_SIGMAS", "gps_course_start_s", "gps_speed_over", "gps_noise_m",
           "gps_heading"]

COURSE_MIN_SPEED_SIGMAS = 4.0
"""A fix's course enters the heading only where its speed is at least this many stds of its
velocity fit; below, the fix noise alone makes such a speed often enough that its course
says nothing. A standing car's fitted speed exceeds 4 stds with probability exp(-8) at one
fix; of 400 noise draws of a standing car (1.5 m fixes at 10 Hz) 7 take a course from 5 s
of fixes and 2 from 15 s (23 and 18 at 3.5 stds, none at 4.5;
``tests/core/test_gps_motion.py::test_a_standing_car_takes_no_gps_course``, decision 0033)."""


def gps_speed_over(gps: GpsFixes, t0_s: float, t1_s: float) -> float:
    """Horizontal speed (m/s) of the least-squares line through the fixes in ``[t0_s, t1_s]``.

    NaN with fewer than two fixes.
    """
    sel = (gps.t_s >= t0_s - 1e-9) & (gps.t_s <= t1_s + 1e-9)
    if sel.sum() < 2:
        return float("nan")
    t = gps.t_s[sel] - t0_s
    A = np.stack([np.ones(len(t)), t], axis=1)
    coef, *_ = np.linalg.lstsq(A, gps.p_enu_m[sel], rcond=None)
    return float(np.hypot(coef[1, 0], coef[1, 1]))


def gps_noise_m(gps: GpsFixes) -> float:
    """Per-axis horizontal noise std (m) of the fixes, from their second differences.

    For white noise of std ``sigma`` on fixes at a steady rate,
    ``p[k+1] - 2 p[k] + p[k-1]`` has std ``sqrt(6) sigma``; the motion adds ``a dt^2``
    (1 cm at 1 m/s^2 and 10 Hz). Robust (median absolute deviation), so that a few jumps
    do not count. NaN with fewer than three fixes.

    Parameters
    ----------
    gps : fixes, ENU (m).
    """
    p = np.asarray(gps.p_enu_m, dtype=float)[:, :2]
    if len(p) < 3:
        return float("nan")
    d2 = (p[2:] - 2.0 * p[1:-1] + p[:-2]).ravel()
    return float(1.4826 * np.median(np.abs(d2)) / np.sqrt(6.0))


def _courses(gps: GpsFixes, params: ImuParams
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each fix's course over ground (rad) and speed (m/s) over ``params.course_window_s``,
    the std of that velocity fit (m/s; from the fixes' noise over the fix's own window, 0.2
    where the noise is unknown), and whether its course means something: the speed is at
    least ``params.min_speed_mps`` and :data:`COURSE_MIN_SPEED_SIGMAS` stds."""
    yaw_c, v = course_over_ground(gps.t_s, gps.p_enu_m, params.course_window_s, 0.0)
    speed = np.hypot(v[:, 0], v[:, 1])
    sigma_gps = gps_noise_m(gps)
    sigma_v = (sigma_gps * slope_noise_gain(gps.t_s, params.course_window_s / 2.0)
               if np.isfinite(sigma_gps) else np.full(len(gps), 0.2))
    sigma_v = np.maximum(sigma_v, 1e-3)
    moving = np.isfinite(speed) & (speed >= params.min_speed_mps) \
        & (speed >= COURSE_MIN_SPEED_SIGMAS * sigma_v)
    return yaw_c, speed, sigma_v, moving


def gps_course_start_s(gps: GpsFixes, params: ImuParams) -> float | None:
    """Time (s, the clock of ``gps.t_s``) of the first fix whose course over ground means
    something (the car moves faster than ``params.min_speed_mps`` and
    :data:`COURSE_MIN_SPEED_SIGMAS` stds of its velocity fit, as :func:`gps_heading` takes
    a fix), or None where none does: before it the fixes show no heading."""
    if len(gps) < 2:
        return None
    moving = _courses(gps, params)[3]
    return float(gps.t_s[int(np.argmax(moving))]) if moving.any() else None


def gps_heading(
    imu: ImuSamples, gps: GpsFixes, R_rel: np.ndarray, params: ImuParams
) -> tuple[float, float | None, str, float]:
    """Initial yaw from the GPS course of the fixes that move, carried back by the gyro.

    ``R_rel`` (N, 3, 3) is the attitude integrated from a yaw-0 levelled start, so
    ``R(t) = Rz(yaw0) R_rel(t)`` and every fix ``k`` gives ``yaw0 = course_k - yaw_rel_k``,
    with ``yaw_rel_k`` the gyro yaw averaged over the same ``course_window_s`` as the course
    fit (the course of a window is the mean direction over it). The fixes used are those
    faster than ``min_speed_mps`` with a full window, over ``heading_horizon_s`` from the
    first of them (a walking-pace drive gives its heading too, not only one faster than a
    fixed speed), and at least :data:`COURSE_MIN_SPEED_SIGMAS` stds of their velocity fit;
    their estimates are combined by a circular mean weighted by ``1 / sigma_k^2``,
    ``sigma_k = sigma_v,k / speed_k`` (``sigma_v,k``: the course fit's velocity std from the
    fixes' noise, :func:`gps_noise_m`, over the fix's own window,
    :func:`~odofuse.core.gnss.slope_noise_gain`: one cut short by the end of the fixes has
    more). Assumes the car drives forward (course = heading, no side slip).

    Returns
    -------
    yaw0_rad : heading at the first IMU sample (0 when no fix moves fast enough).
    sigma_rad : its std (overlapping windows counted once per window), or None when unknown.
    detail : how it was obtained.
    t_last_s : time of the last fix the course fits read (s, the clock of ``gps.t_s``): the
        window of the last fix used reaches half ``course_window_s`` past it; the first fix's
        time when none moved fast enough.
    """
    W = params.course_window_s
    half = W / 2.0
    yaw_c, speed, sigma_v, moving = _courses(gps, params)
    margin = np.minimum(gps.t_s - gps.t_s[0], gps.t_s[-1] - gps.t_s)
    inside = (gps.t_s >= imu.t_s[0]) & (gps.t_s <= imu.t_s[-1])
    fast = inside & moving
    ok = fast & (margin >= half - 1e-9)
    if not ok.any() and fast.any():
        # fixes spanning less than the window: the fix whose window is the most complete
        ok = np.zeros(len(fast), bool)
        ok[int(np.argmax(np.where(fast, margin, -np.inf)))] = True
    if not ok.any():
        return (0.0, None, "heading 0 (GPS never faster than min_speed_mps)",
                float(gps.t_s[0]))
    t_ok = gps.t_s[ok]
    ok &= gps.t_s <= t_ok[0] + params.heading_horizon_s + 1e-9
    yaw_rel = np.unwrap(rpy_from_rot(R_rel)[:, 2])
    yaw_rel_w = window_mean_1d(imu.t_s, yaw_rel, half)
    yaw_rel_k = np.interp(gps.t_s[ok], imu.t_s, yaw_rel_w)
    delta = wrap_angle(yaw_c[ok] - yaw_rel_k)
    w = (speed[ok] / sigma_v[ok]) ** 2  # 1 / each course's variance
    yaw0 = float(circular_mean(delta, w))
    t_used = gps.t_s[ok]
    n_indep = 1.0 + (t_used[-1] - t_used[0]) / W
    sigma_fit = 1.0 / np.sqrt(w.sum() / len(w)) / np.sqrt(n_indep)
    spread = float(np.sqrt(np.sum(w * wrap_angle(delta - yaw0) ** 2) / w.sum()))
    sigma = float(np.clip(max(sigma_fit, spread / np.sqrt(n_indep)), 2e-3, np.pi))
    t_last = float(gps.t_s[gps.t_s <= t_used[-1] + half + 1e-9][-1])
    return yaw0, sigma, (f"heading from GPS course at t={t_used[0] - imu.t_s[0]:.2f}-"
                         f"{t_used[-1] - imu.t_s[0]:.2f} s ({len(t_used)} fixes, "
                         f"sigma {np.degrees(sigma):.1f} deg)"), t_last
