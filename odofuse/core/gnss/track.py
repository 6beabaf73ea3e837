"""The "GPS alone" sensor: course over ground from the fixes and the track it gives."""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import make_T, rot_z
from odofuse.core.types import GpsFixes, Trajectory

__all__ = ["course_over_ground", "gps_trajectory", "slope_noise_gain"]


def _windows(t_s: np.ndarray, half_window_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each sample's window ``|t - t_k| <= half_window_s``: its first and one-past-last
    index, and the times since the first sample (prefix sums over ``[lo, hi)`` give the
    window sums)."""
    t = t_s - t_s[0]
    tol = 1e-9 * max(1.0, float(t[-1]))  # so that float rounding keeps windows symmetric
    lo = np.searchsorted(t, t - half_window_s - tol, side="left")
    hi = np.searchsorted(t, t + half_window_s + tol, side="right")
    return lo, hi, t


def _window_sum(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    c = np.concatenate([np.zeros((1,) + a.shape[1:]), np.cumsum(a, axis=0)])
    return c[hi] - c[lo]


def _local_slopes(t_s: np.ndarray, y: np.ndarray, half_window_s: float) -> np.ndarray:
    """Least-squares slope of ``y`` (N, D) against time inside ``|t - t_k| <= half_window_s``.

    Vectorised with prefix sums; a window with fewer than two samples gives NaN.
    """
    lo, hi, t = _windows(t_s, half_window_s)
    n = (hi - lo).astype(float)[:, None]
    s_t, s_tt = _window_sum(t, lo, hi)[:, None], _window_sum(t * t, lo, hi)[:, None]
    s_y, s_ty = _window_sum(y, lo, hi), _window_sum(t[:, None] * y, lo, hi)
    den = n * s_tt - s_t**2
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (n * s_ty - s_t * s_y) / den
    slope[(n[:, 0] < 2) | (den[:, 0] <= 1e-12)] = np.nan
    return slope


def slope_noise_gain(t_s: np.ndarray, half_window_s: float) -> np.ndarray:
    """(N,) std of :func:`course_over_ground`'s velocity per unit position noise (1/s): the
    least-squares slope over the fixes inside ``|t - t_k| <= half_window_s`` has std
    ``sigma * gain_k`` for white position noise of std ``sigma``, ``gain_k =
    sqrt(n / (n sum t^2 - (sum t)^2))`` over its window (a window cut short at an end of the
    track has fewer fixes over a shorter span, so a larger gain); inf where the window holds
    fewer than two fixes."""
    t_s = np.asarray(t_s, dtype=float)
    if len(t_s) == 0:
        return np.zeros(0)
    lo, hi, t = _windows(t_s, half_window_s)
    n = (hi - lo).astype(float)
    den = n * _window_sum(t * t, lo, hi) - _window_sum(t, lo, hi) ** 2
    out = np.full(len(t), np.inf)
    ok = (n >= 2) & (den > 1e-12)
    out[ok] = np.sqrt(n[ok] / den[ok])
    return out


def course_over_ground(
    t_s: np.ndarray,
    p_enu_m: np.ndarray,
    window_s: float = 2.0,
    min_speed_mps: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Course (yaw of the velocity) and horizontal velocity from positions.

    The velocity at each fix is the least-squares slope of the positions over the fixes within
    ``window_s / 2`` of it (the noise-optimal finite difference; for SPS noise of 1.5 m and a
    2 s window at 10 Hz its per-axis sigma is about 0.5 m/s). Where the speed is below
    ``min_speed_mps`` the course is held from the previous fix (the first valid course is
    held backwards); when no fix moves fast enough the course is 0 (east).

    Parameters
    ----------
    t_s : (N,) seconds. p_enu_m : (N, 3) east, north, up (m).
    window_s : width of the fitting window (s). min_speed_mps : speed below which yaw is held.

    Returns
    -------
    yaw_rad : (N,) course, 0 = east, counter-clockwise positive (the OXTS convention).
    v_enu_mps : (N, 3) fitted velocity (NaN where fewer than two fixes are in the window).
    """
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(p_enu_m, dtype=float)
    if len(t) < 2:
        return np.zeros(len(t)), np.full((len(t), 3), np.nan)
    v = _local_slopes(t, p, window_s / 2.0)
    speed = np.hypot(v[:, 0], v[:, 1])
    valid = np.isfinite(speed) & (speed >= min_speed_mps)
    if not valid.any():
        return np.zeros(len(t)), v
    yaw = np.where(valid, np.arctan2(v[:, 1], v[:, 0]), np.nan)
    last = np.maximum.accumulate(np.where(valid, np.arange(len(t)), -1))
    last[last < 0] = int(np.argmax(valid))
    return yaw[last], v


def gps_trajectory(
    fixes: GpsFixes, window_s: float = 2.0, min_speed_mps: float = 2.0
) -> Trajectory:
    """The "GPS alone" sensor model as a track ``T_level_imu``.

    Positions are the fixes' ENU coordinates; yaw is the course over ground
    (:func:`course_over_ground`: local least-squares velocity over ``window_s``, held while
    slower than ``min_speed_mps``); roll = pitch = 0 (a GPS does not observe them).

    Parameters
    ----------
    fixes : GPS fixes (ENU about the dataset's first fix), at least one.

    Returns
    -------
    ``Trajectory(fixes.t_s, T_level_imu, world="level", body="imu")``, one pose per fix
    (fewer poses than frames where outages removed fixes).
    """
    yaw, _ = course_over_ground(fixes.t_s, fixes.p_enu_m, window_s, min_speed_mps)
    T = make_T(rot_z(yaw), fixes.p_enu_m)
    return Trajectory(fixes.t_s, T, world="level", body="imu")
