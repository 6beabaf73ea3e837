"""The true motion of the synthetic car: speed profile, turns, road grade and banking.

- World frame = local level frame (x east, y north, z up) with its origin at the first
  IMU position; the ground is the plane ``z = -imu.height_m``.
- Motion: the IMU follows a C2 path at constant height. Speed is a piecewise quintic
  "smootherstep" profile (continuous acceleration and jerk): at rest for
  ``route.rest_start_s`` (bias estimation), accelerate, cruise, brake to a stop (~0.1 of
  the moving time), start again; heading integrates ``v * kappa(s)`` with two smooth curves
  (sin^2 curvature bumps in arc length, so the car never turns on the spot). Pitch and roll
  are small: a random static offset, the suspension's response to longitudinal/lateral
  acceleration, and a gentle speed-scaled oscillation.
- Long drives (``route.legs > 1``): the speed profile repeats ``legs`` times (accelerate,
  cruise, brake, stand ~0.1 of a leg), with two turns per leg whose angle keeps the
  lateral acceleration below 3 m/s^2.
- Highways (``route.road = "highway"``): the car drives at ``route.max_speed_mps`` from the
  first frame to the last (no standstill), through two curves of 6-17 deg, each cut so
  that the lateral acceleration stays below 1.5 m/s^2 (a design speed's curve radius).
- Grades (``route.max_grade_pct > 0``): the ground is a :class:`~odofuse.sim.world.Terrain`
  (four cosines of 250-800 m wavelength) scaled so that its steepest slope on the path is
  ``max_grade_pct``; the IMU rides ``imu.height_m`` above it, pitched and rolled with the
  surface (``pitch = -atan(grade)``, ``roll = atan(cross slope / sqrt(1 + grade^2))``),
  so the grade along the path never exceeds ``max_grade_pct``. Horizontal speed follows
  the profile. Banking (``route.max_bank_pct > 0``): in curves the road is superelevated by
  ``e = max_bank tanh(kappa v_top^2 / (g max_bank))`` (towards the inside) and the car rolls
  by ``-atan(e)``; the rendered terrain does not show the superelevation (over the car's
  half width it is < 5 cm).
- Frame jitter (``camera.frame_jitter_std_s > 0``): each camera time is the OXTS time plus
  ``N(0, frame_jitter_std_s^2)`` (clipped to a quarter frame), and the IMU poses at those
  times come from cubic Hermite interpolation of the 200 Hz motion.

The terrain and the frame jitter draw from streams of their own (children of the motion's
stream), so switching them on leaves every other draw as it was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.geometry import make_T, rot_from_rpy
from odofuse.sim.params import SyntheticParams
from odofuse.sim.world import Terrain

__all__ = ["GRAVITY_MPS2", "TrueMotion", "simulate_motion"]

GRAVITY_MPS2 = 9.81
_OVERSAMPLE = 20
_MIN_RADIUS_M = 8.0
_SPEED_KNOTS = ((0.0, 0.0), (0.22, 1.0), (0.42, 1.0), (0.62, 0.0), (0.72, 0.0), (0.9, 0.8),
                (1.0, 0.8))
"""(fraction of the moving time, fraction of the top speed): accelerate, cruise, brake,
stand still, start again."""
_LEG_KNOTS = ((0.0, 0.0), (0.2, 1.0), (0.75, 1.0), (0.9, 0.0), (1.0, 0.0))
"""One leg of a long drive (fractions of the leg): accelerate, cruise, brake, stand."""
_MAX_LAT_ACCEL_MPS2 = 3.0
_HIGHWAY_LAT_ACCEL_MPS2 = 1.5
_CRUISE_KNOTS = ((0.0, 1.0), (1.0, 1.0))
"""A highway: the top speed all along."""
_TERRAIN_WAVELENGTH_M = (250.0, 800.0)


@dataclass(frozen=True)
class TrueMotion:
    """True IMU motion at the frame times (level frame, origin at the first IMU position).

    Attributes
    ----------
    t_s : (N,) seconds from the first frame.
    T_level_imu : (N, 4, 4) poses. rpy_rad : (N, 3) roll, pitch, yaw.
    v_level_mps : (N, 3) velocity. a_level_mps2 : (N, 3) kinematic acceleration.
    omega_imu_radps : (N, 3) angular rate in the IMU frame.
    path_xy_m : (M, 2) the path on a fine time grid (for placing the street).
    terrain : the ground's height field, or None (flat ground).
    t_cam_s : (N,) camera times (with frame jitter), or None (= ``t_s``).
    T_level_imu_cam : (N, 4, 4) IMU poses at ``t_cam_s``, or None (= ``T_level_imu``).
    """

    t_s: np.ndarray
    T_level_imu: np.ndarray
    rpy_rad: np.ndarray
    v_level_mps: np.ndarray
    a_level_mps2: np.ndarray
    omega_imu_radps: np.ndarray
    path_xy_m: np.ndarray
    terrain: Terrain | None = None
    t_cam_s: np.ndarray | None = None
    T_level_imu_cam: np.ndarray | None = None


def _smootherstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2), 30 * x**2 * (1 - x) ** 2


def _speed(t: np.ndarray, rest_s: float, move_s: float, v_top: float,
           knots: tuple = _SPEED_KNOTS) -> tuple[np.ndarray, ...]:
    """Speed (m/s) and its derivative on the times ``t`` (s)."""
    v, dv = np.zeros_like(t), np.zeros_like(t)
    u = (t - rest_s) / move_s
    for (u0, s0), (u1, s1) in zip(knots[:-1], knots[1:]):
        m = (u >= u0) & (u <= u1) if u0 > 0 else (u <= u1)
        f, df = _smootherstep((u[m] - u0) / (u1 - u0))
        v[m] = v_top * (s0 + (s1 - s0) * f)
        dv[m] = v_top * (s1 - s0) * df / ((u1 - u0) * move_s)
    last = u > 1.0
    v[last] = v_top * knots[-1][1]
    return v, dv


def _leg_knots(legs: int) -> tuple:
    """Speed knots of ``legs`` repeats of :data:`_LEG_KNOTS` over the moving time."""
    out = [_LEG_KNOTS[0]]
    for i in range(legs):
        out += [((i + u) / legs, f) for u, f in _LEG_KNOTS[1:]]
    return tuple(out)


def _leg_turns(legs: int, v_top: float, total_m: float, rng: np.random.Generator,
               angle_rad: tuple[float, float] = (np.pi / 6, np.pi / 2),
               max_lat_mps2: float = _MAX_LAT_ACCEL_MPS2) -> tuple:
    """Two turns per leg, ``(f0, f1, angle)`` in fractions of the drive's length; each angle
    (uniform in ``angle_rad``, random side) is cut so that ``v_top^2 kappa_max <=
    max_lat_mps2``."""
    turns = []
    for i in range(legs):
        for a, b in ((0.12, 0.42), (0.52, 0.82)):
            f0, f1 = (i + a) / legs, (i + b) / legs
            cap = max_lat_mps2 * (f1 - f0) * total_m / (2.0 * max(v_top, 1e-9) ** 2)
            angle = min(rng.uniform(*angle_rad), cap)
            turns.append((f0, f1, rng.choice([-1.0, 1.0]) * angle))
    return tuple(turns)


def _make_terrain(path_xy: np.ndarray, ground_z_m: float, max_grade: float,
                  rng: np.random.Generator) -> Terrain:
    """Four cosines of random direction, 250-800 m wavelength and equal slope, scaled so
    that the steepest slope ``|grad G|`` on ``path_xy`` (M, 2) is ``max_grade`` (a
    fraction), shifted so that ``G(0, 0) = ground_z_m``."""
    lam = rng.uniform(*_TERRAIN_WAVELENGTH_M, size=4)
    az = rng.uniform(-np.pi, np.pi, size=4)
    k = (2 * np.pi / lam)[:, None] * np.stack([np.cos(az), np.sin(az)], axis=1)
    amp = lam / (2 * np.pi)  # unit slope each, scaled below
    phase = rng.uniform(0, 2 * np.pi, size=4)
    unit = Terrain(0.0, k, amp, phase)
    _, gx, gy = unit.height_grad(path_xy[:, 0], path_xy[:, 1])
    amp = amp * max_grade / max(float(np.max(np.hypot(gx, gy))), 1e-12)
    z0 = ground_z_m - float(np.sum(amp * np.cos(phase)))
    return Terrain(z0, k, amp, phase)


def _curvature(s: np.ndarray, total_m: float, turns: tuple) -> np.ndarray:
    """Curvature (1/m) along arc length ``s``: sin^2 bumps turning by each angle, the angle
    reduced where needed so that the turn radius stays above ``_MIN_RADIUS_M``."""
    k = np.zeros_like(s)
    for f0, f1, angle in turns:
        s0, length = f0 * total_m, (f1 - f0) * total_m
        if length <= 0:
            continue
        angle = np.sign(angle) * min(abs(angle), length / (2.0 * _MIN_RADIUS_M))
        x = (s - s0) / length
        m = (x >= 0) & (x <= 1)
        k[m] += angle * 2.0 / length * np.sin(np.pi * x[m]) ** 2
    return k


def _cumtrapz(y: np.ndarray, dt: float) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * dt)])


def _body_rate(rpy: np.ndarray, rpy_dot: np.ndarray) -> np.ndarray:
    """Angular rate in the body frame from ZYX Euler angles and their rates."""
    r, p = rpy[:, 0], rpy[:, 1]
    dr, dp, dy = rpy_dot.T
    return np.stack([dr - dy * np.sin(p),
                     dp * np.cos(r) + dy * np.sin(r) * np.cos(p),
                     -dp * np.sin(r) + dy * np.cos(r) * np.cos(p)], axis=1)


def simulate_motion(params: SyntheticParams, rng: np.random.Generator) -> TrueMotion:
    """The true car motion sampled at the frame times (see the module docstring)."""
    route = params.route
    t_end = (route.n_frames - 1) / route.rate_hz
    dt = 1.0 / (route.rate_hz * _OVERSAMPLE)
    t = np.arange(route.n_frames * _OVERSAMPLE - _OVERSAMPLE + 1) * dt
    rest = min(route.rest_start_s, 0.3 * t_end)
    move = t_end - rest
    highway = route.road == "highway"
    knots = (_CRUISE_KNOTS if highway else _SPEED_KNOTS if route.legs == 1
             else _leg_knots(route.legs))
    steep = max(abs(b[1] - a[1]) / (b[0] - a[0]) for a, b in zip(knots, knots[1:]))
    v_top = route.max_speed_mps
    if steep > 0:
        v_top = min(v_top, route.max_accel_mps2 * move / (1.875 * steep))
    v, dv = _speed(t, rest, move, v_top, knots)
    s = _cumtrapz(v, dt)
    if highway:
        turns = _leg_turns(1, v_top, max(s[-1], 1e-9), rng, (0.1, 0.3), _HIGHWAY_LAT_ACCEL_MPS2)
    elif route.legs == 1:
        sign = rng.choice([-1.0, 1.0], size=2)
        turns = ((0.2, 0.5, sign[0] * rng.uniform(0.45, 0.65)),
                 (0.68, 0.95, sign[1] * rng.uniform(0.7, 0.95)))
    else:
        turns = _leg_turns(route.legs, v_top, max(s[-1], 1e-9), rng)
    kappa = _curvature(s, max(s[-1], 1e-9), turns)
    yaw_rate = v * kappa
    yaw = rng.uniform(-np.pi, np.pi) + _cumtrapz(yaw_rate, dt)
    x, y = _cumtrapz(v * np.cos(yaw), dt), _cumtrapz(v * np.sin(yaw), dt)
    a_lat = v * yaw_rate
    osc = (v / max(v_top, 1e-9))
    ph = rng.uniform(0, 2 * np.pi, size=2)
    pitch = (rng.normal(0, 0.004) - 0.006 * dv
             + 0.002 * osc * np.sin(2 * np.pi * 0.7 * t + ph[0]))
    roll = (rng.normal(0, 0.004) + 0.008 * a_lat
            + 0.0015 * osc * np.sin(2 * np.pi * 0.45 * t + ph[1]))
    c, sn = np.cos(yaw), np.sin(yaw)
    a_level = np.stack([dv * c - a_lat * sn, dv * sn + a_lat * c, np.zeros_like(t)], axis=1)
    v_level = np.stack([v * c, v * sn, np.zeros_like(t)], axis=1)
    z = np.zeros_like(t)
    r_terrain, r_jitter = rng.spawn(2)  # children: the draws above stay as they were
    terrain = None
    if route.max_grade_pct > 0:
        terrain = _make_terrain(np.stack([x, y], axis=1), -params.imu.height_m,
                                route.max_grade_pct / 100.0, r_terrain)
        z, pitch, roll = _on_terrain(terrain, x, y, yaw, v_level, a_level, pitch, roll,
                                     params.imu.height_m)
    if route.max_bank_pct > 0:
        e = route.max_bank_pct / 100.0
        roll = roll - np.arctan(e * np.tanh(kappa * v_top**2 / (GRAVITY_MPS2 * e)))
    rpy = np.stack([roll, pitch, yaw], axis=1)
    rpy_dot = np.stack([np.gradient(roll, dt), np.gradient(pitch, dt), yaw_rate], axis=1)
    k = np.arange(route.n_frames) * _OVERSAMPLE
    R = rot_from_rpy(roll[k], pitch[k], yaw[k])
    p = np.stack([x[k], y[k], z[k]], axis=1)
    t_cam = T_cam = None
    if params.camera.frame_jitter_std_s > 0:
        quarter = 0.25 / route.rate_hz
        t_cam = t[k] + np.clip(r_jitter.normal(0.0, params.camera.frame_jitter_std_s, len(k)),
                               -quarter, quarter)
        t_cam = np.clip(t_cam, 0.0, t[-1])
        T_cam = _poses_at(t, np.stack([x, y, z], axis=1), v_level, rpy, rpy_dot, t_cam)
    return TrueMotion(t_s=t[k], T_level_imu=make_T(R, p), rpy_rad=rpy[k],
                      v_level_mps=v_level[k], a_level_mps2=a_level[k],
                      omega_imu_radps=_body_rate(rpy[k], rpy_dot[k]),
                      path_xy_m=np.stack([x, y], axis=1)[:: _OVERSAMPLE // 4],
                      terrain=terrain, t_cam_s=t_cam, T_level_imu_cam=T_cam)


def _on_terrain(terrain: Terrain, x: np.ndarray, y: np.ndarray, yaw: np.ndarray,
                v_level: np.ndarray, a_level: np.ndarray, pitch: np.ndarray, roll: np.ndarray,
                height_m: float) -> tuple[np.ndarray, ...]:
    """Put the path on the terrain: height, vertical velocity and acceleration (written into
    ``v_level``/``a_level`` column z), and pitch/roll with the surface added.

    Returns ``(z, pitch, roll)``; ``z = G(x, y) + height_m``.
    """
    G, gx, gy = terrain.height_grad(x, y)
    hxx, hxy, hyy = terrain.hessian(x, y)
    vx, vy = v_level[:, 0], v_level[:, 1]
    v_level[:, 2] = gx * vx + gy * vy
    a_level[:, 2] = (hxx * vx * vx + 2 * hxy * vx * vy + hyy * vy * vy
                     + gx * a_level[:, 0] + gy * a_level[:, 1])
    grade = gx * np.cos(yaw) + gy * np.sin(yaw)
    cross = -gx * np.sin(yaw) + gy * np.cos(yaw)
    pitch = pitch - np.arctan(grade)
    roll = roll + np.arctan(cross / np.sqrt(1.0 + grade**2))
    return G + height_m, pitch, roll


def _poses_at(t: np.ndarray, p: np.ndarray, v: np.ndarray, rpy: np.ndarray,
              rpy_dot: np.ndarray, t_query: np.ndarray) -> np.ndarray:
    """(K, 4, 4) poses at ``t_query`` from the fine-grid motion: cubic Hermite interpolation
    of position (with the velocity) and of roll, pitch, yaw (with their rates)."""
    from scipy.interpolate import CubicHermiteSpline

    pos = CubicHermiteSpline(t, p, v, axis=0)(t_query)
    ang = CubicHermiteSpline(t, rpy, rpy_dot, axis=0)(t_query)
    return make_T(rot_from_rpy(ang[:, 0], ang[:, 1], ang[:, 2]), pos)
