"""A synthetic KITTI-raw drive: car-like motion, consistent IMU/OXTS, rendered stereo images.

``generate_drive`` writes ``out_dir/<date>/calib_*.txt`` and
``out_dir/<date>/<date>_drive_<drive>_sync/{image_00,image_01,oxts}`` in the official
layout, so the drive is read by the same loader as real data
(:func:`odofuse.data.loaders.load_kitti_raw`).

Choices (documented here, checked in tests):

- World frame = local level frame (x east, y north, z up) with its origin at the first
  IMU position; the ground is the plane ``z = -imu_height_m``.
- Motion: the IMU follows a C2 path at constant height. Speed is a piecewise quintic
  "smootherstep" profile (continuous acceleration and jerk): at rest for ``rest_start_s``
  (bias estimation), accelerate, cruise, brake to a stop (~0.1 of the moving time), start
  again; heading integrates ``v * kappa(s)`` with two smooth curves (sin^2 curvature bumps
  in arc length, so the car never turns on the spot). Pitch and roll are small: a random
  static offset, the suspension's response to longitudinal/lateral acceleration, and a
  gentle speed-scaled oscillation.
- Long drives (``legs > 1``): the speed profile repeats ``legs`` times (accelerate,
  cruise, brake, stand ~0.1 of a leg), with two turns per leg whose angle keeps the
  lateral acceleration below 3 m/s^2.
- Grades (``max_grade_pct > 0``): the ground is a :class:`~odofuse.vision.render.Terrain`
  (four cosines of 250-800 m wavelength) scaled so that its steepest slope on the path is
  ``max_grade_pct``; the IMU rides ``imu_height_m`` above it, pitched and rolled with the
  surface (``pitch = -atan(grade)``, ``roll = atan(cross slope / sqrt(1 + grade^2))``),
  so the grade along the path never exceeds ``max_grade_pct``. Horizontal speed follows
  the profile. Banking (``max_bank_pct > 0``): in curves the road is superelevated by
  ``e = max_bank tanh(kappa v_top^2 / (g max_bank))`` (towards the inside) and the car rolls
  by ``-atan(e)``; the rendered terrain does not show the superelevation (over the car's
  half width it is < 5 cm).
- IMU: ``accel = R_level_imu^T (a_level - g)``, ``g = (0, 0, -9.81)`` (at rest it reads
  +9.81 on z), ``gyro`` = body angular rate. Errors: with ``imu="custom"`` a constant bias
  drawn once per axis (``N(0, *_bias_*)``) and white noise per sample (``N(0, *_noise_*)``;
  the defaults are a consumer MEMS IMU); with a grade of
  :data:`odofuse.core.noise.IMU_GRADES` its datasheet white noise, a turn-on bias and a
  Gauss-Markov bias random walk (correlation time ``imu_bias_tau_s``). The OXTS record
  stores these readings; position, attitude and velocity in it are the truth.
- IMU mounting (``imu_mount_rpy_deg``, default zero): the IMU is turned in the car by
  ``R_car_imu = Rz(yaw) Ry(pitch) Rx(roll)``; its readings (true specific force and rate,
  then the errors) are in its own axes, ``R_car_imu^T`` times the car's. Everything else
  stays in the car frame (the frame "imu" of the tracks, :mod:`odofuse.core.mounting`):
  the OXTS poses, velocities and forward/left/up columns, the ground truth and
  ``T_cam0_imu``.
- Position to lat/lon/alt: inverse of the devkit's Mercator about the origin, so the
  reader's ground truth equals the generated trajectory to rounding.
- OXTS/IMU samples are exactly ``1 / rate_hz`` apart. Images share those timestamps unless
  ``frame_jitter_std_s > 0``: then each camera time is the OXTS time plus
  ``N(0, frame_jitter_std_s^2)`` (clipped to a quarter frame), the images are rendered at
  the poses of those times (cubic Hermite interpolation of the 200 Hz motion), and the
  drive also holds ``poses_cam0.txt`` (KITTI poses format, ``T_cam0first_cam0`` at the camera
  times), the ground truth that :func:`odofuse.data.loaders.load_synthetic` reads instead
  of the OXTS poses.
- Wheel speed: the forward speed of the car (its x axis, ``(R_level_imu^T v_level)_x``
  of the motion, which is in the car frame) at the OXTS times, times
  ``1 + speed_scale_error``, plus white noise ``N(0, speed_noise_mps^2)``; exactly 0 at
  standstill (as a wheel encoder reads). Written to ``speed/speed.txt``
  (:mod:`odofuse.io.speed_files`).
- Images: :func:`odofuse.vision.render.render_view` of both cameras (cam1 = cam0 shifted by
  ``+baseline_m`` along cam0 x, rectified, ``R_rect_00 = I``) plus Gaussian sensor noise.
- Calibration errors (``calib_error_*``, default 0): the images, IMU, OXTS and ground truth
  use the true calibration; only the written ``calib_*.txt`` carry the errors, as a real
  rig's calibration would. ``calib_error_baseline_pct``: written baseline = true
  ``* (1 + pct / 100)``. ``calib_error_principal_px``: the written ``cx`` and ``cy`` of both
  cameras are the true ones plus this (same sign, same amount on both axes and cameras).
  ``calib_error_cam_imu_deg``: the written camera is yawed by this angle about the IMU's z
  axis (up; positive turns the camera's view to the left), about its own centre:
  written ``R_imu_cam = Rz(angle) R_imu_cam``, the camera's position in the IMU frame
  unchanged. With that error the drive also holds ``poses_cam0.txt`` (the true cam0
  poses), so the ground truth does not go through the written ``T_cam0_imu``.

Independent random streams (``rng.spawn``) feed the motion, the IMU errors, the world,
the image noise and the wheel speed's noise, so :func:`synthetic_scene` rebuilds the same
scene from the same seed; the terrain and the frame jitter have streams of their own
(children of the motion's), so switching them on leaves every other draw as it was.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odofuse.core.geodesy import level_m_to_lla
from odofuse.core.geometry import inv_T, make_T, rot_from_rpy, so3_exp, wrap_angle
from odofuse.core.noise import IMU_GRADES, imu_errors, imu_grade
from odofuse.data._scene import build_world
from odofuse.errors import ConfigError
from odofuse.io import kitti
from odofuse.io.speed_files import SPEED_FILE, write_speed
from odofuse.vision.image_io import write_gray_png
from odofuse.vision.render import BoxWorld, Terrain, render_view

__all__ = [
    "GENERATOR_VERSION",
    "GRAVITY_MPS2",
    "SyntheticParams",
    "TrueMotion",
    "SyntheticScene",
    "synthetic_T_cam0_imu",
    "written_T_cam0_imu",
    "simulate_motion",
    "imu_readings",
    "oxts_records",
    "wheel_speed",
    "synthetic_scene",
    "render_stereo",
    "generate_drive",
    "CAMERA_POSES_FILE",
]

_CHUNK_FRAMES = 10  # stereo frames per render task (the progress bar's step)

CAMERA_POSES_FILE = "poses_cam0.txt"
"""Ground truth at the camera times of a drive with frame jitter or a camera-IMU
calibration error (in the drive folder)."""

GENERATOR_VERSION = "3"  # 2: each frame's image noise from its own stream; 3: wheel speed
"""Bump whenever the generator's output for the same parameters and seed changes."""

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
_CALIB_ERROR_BOUNDS = (("calib_error_baseline_pct", 5.0, "%"),
                       ("calib_error_principal_px", 20.0, "px"),
                       ("calib_error_cam_imu_deg", 5.0, "deg"))
"""(key, largest magnitude, unit) of the written calibration's errors."""
_TERRAIN_WAVELENGTH_M = (250.0, 800.0)


@dataclass(frozen=True)
class SyntheticParams:
    """Parameters of a synthetic drive (the defaults: ~30 s at 10 Hz, KITTI-like camera).

    IMU error defaults are a consumer MEMS IMU: white noise per 10 Hz sample
    (``accel_noise_mps2``, ``gyro_noise_radps``) and the std of a constant per-axis bias,
    used with ``imu="custom"``; a grade name of :data:`odofuse.core.noise.IMU_GRADES`
    (``oxts_rt3003``, ``tactical_mems``, ``consumer_mems``) replaces them by its datasheet
    figures and a bias random walk (Gauss-Markov, correlation time ``imu_bias_tau_s``).
    Realism options (off by default): ``legs`` (repeats of drive-brake-stop),
    ``max_grade_pct`` (road grade bound, %), ``max_bank_pct`` (superelevation in curves,
    %), ``frame_jitter_std_s`` (camera time jitter, s), ``imu_mount_rpy_deg`` (the IMU
    turned in the car, deg), ``calib_error_baseline_pct`` (%, within +-5),
    ``calib_error_principal_px`` (px, within +-20), ``calib_error_cam_imu_deg`` (deg,
    within +-5) (errors of the written calibration only); see the module docstring.
    The wheel-speed sensor reads ``1 + speed_scale_error`` times the true forward speed
    plus white noise of std ``speed_noise_mps`` (m/s) per sample.
    """

    n_frames: int = 300
    rate_hz: float = 10.0
    image_width_px: int = 1241
    image_height_px: int = 376
    fx_px: float = 718.856
    fy_px: float = 718.856
    cx_px: float = 607.1928
    cy_px: float = 185.2157
    baseline_m: float = 0.54
    imu_height_m: float = 0.93
    max_speed_mps: float = 10.0
    max_accel_mps2: float = 3.5
    rest_start_s: float = 3.0
    accel_noise_mps2: float = 0.02
    accel_bias_mps2: float = 0.05
    gyro_noise_radps: float = 0.001
    gyro_bias_radps: float = 0.0005
    image_noise_std: float = 1.0
    texture_size_px: int = 2048
    render_images: bool = True
    origin_lat_deg: float = 49.0
    origin_lon_deg: float = 8.4
    origin_alt_m: float = 110.0
    date: str = "2030_01_01"
    drive: str = "0001"
    start_time: str = "2030-01-01T12:00:00"
    legs: int = 1
    max_grade_pct: float = 0.0
    max_bank_pct: float = 0.0
    imu: str = "custom"
    imu_bias_tau_s: float = 600.0
    frame_jitter_std_s: float = 0.0
    imu_mount_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    speed_scale_error: float = 0.01
    speed_noise_mps: float = 0.05
    calib_error_baseline_pct: float = 0.0
    calib_error_principal_px: float = 0.0
    calib_error_cam_imu_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.n_frames < 2 or self.rate_hz <= 0:
            raise ConfigError(f"SyntheticParams: need n_frames >= 2 and rate_hz > 0: {self}")
        key = "dataset.synthetic"
        if self.imu != "custom":
            imu_grade(self.imu, f"{key}.imu")
        if self.legs < 1:
            raise ConfigError(f"{key}.legs: must be >= 1, got {self.legs}")
        for name in ("max_grade_pct", "max_bank_pct"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value <= 15.0):
                raise ConfigError(f"{key}.{name}: must be within 0..15 (%), got {value!r}")
        if not (np.isfinite(self.imu_bias_tau_s) and self.imu_bias_tau_s > 0):
            raise ConfigError(f"{key}.imu_bias_tau_s: must be finite and > 0 (s), got "
                              f"{self.imu_bias_tau_s!r}")
        jit = self.frame_jitter_std_s
        if not (np.isfinite(jit) and 0.0 <= jit <= 0.1 / self.rate_hz):
            raise ConfigError(f"{key}.frame_jitter_std_s: must be within 0..{0.1 / self.rate_hz:g}"
                              f" s (a tenth of the frame interval), got {jit!r}")
        if not (np.isfinite(self.speed_scale_error) and abs(self.speed_scale_error) < 0.5):
            raise ConfigError(f"{key}.speed_scale_error: must be finite and within -0.5..0.5, "
                              f"got {self.speed_scale_error!r}")
        if not (np.isfinite(self.speed_noise_mps) and self.speed_noise_mps >= 0):
            raise ConfigError(f"{key}.speed_noise_mps: must be finite and >= 0 (m/s), got "
                              f"{self.speed_noise_mps!r}")
        for name, bound, unit in _CALIB_ERROR_BOUNDS:
            value = getattr(self, name)
            if not (np.isfinite(value) and abs(value) <= bound):
                raise ConfigError(f"{key}.{name}: must be finite and within +-{bound:g} "
                                  f"({unit}), got {value!r}")
        mount = np.asarray(self.imu_mount_rpy_deg, dtype=float)
        if mount.shape != (3,) or not np.all(np.isfinite(mount)) or np.any(np.abs(mount) > 45):
            raise ConfigError(f"{key}.imu_mount_rpy_deg: need [roll, pitch, yaw] in degrees "
                              f"within +-45, got {self.imu_mount_rpy_deg!r}")
        if self.image_width_px < 8 or self.image_height_px < 8 or self.baseline_m <= 0:
            raise ConfigError("SyntheticParams: image too small or baseline_m <= 0")
        if self.texture_size_px & (self.texture_size_px - 1) or self.texture_size_px < 64:
            raise ConfigError("SyntheticParams: texture_size_px must be a power of two >= 64")

    @property
    def K(self) -> np.ndarray:
        """(3, 3) intrinsics of the rectified cameras."""
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px],
                         [0.0, 0.0, 1.0]])

    @property
    def image_size_px(self) -> tuple[int, int]:
        return self.image_width_px, self.image_height_px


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


@dataclass(frozen=True)
class SyntheticScene:
    """Everything a drive is made of, before it is written."""

    params: SyntheticParams
    motion: TrueMotion
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    T_cam0_imu: np.ndarray
    world: BoxWorld | None
    noise_rng: np.random.Generator
    speed_mps: np.ndarray | None = None

    @property
    def T_level_cam0(self) -> np.ndarray:
        """(N, 4, 4) true poses of cam0 in the level frame, at the camera times."""
        T = self.motion.T_level_imu if self.motion.T_level_imu_cam is None else \
            self.motion.T_level_imu_cam
        return T @ inv_T(self.T_cam0_imu)

    @property
    def t_cam_s(self) -> np.ndarray:
        """(N,) camera times (s from the first OXTS sample)."""
        return self.motion.t_s if self.motion.t_cam_s is None else self.motion.t_cam_s


def synthetic_T_cam0_imu() -> np.ndarray:
    """A KITTI-like pose of the IMU in the rectified cam0: the IMU is 1.08 m behind, 0.73 m
    below and 0.32 m left of cam0 (cf. 2011_09_30: -0.316, 0.734, -1.138), with a
    misalignment of a few tenths of a degree. Axes: cam x = -imu y, y = -imu z, z = imu x."""
    R_base = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    R = so3_exp(np.array([0.004, -0.006, 0.003])) @ R_base
    return make_T(R, np.array([-0.32, 0.73, -1.08]))


# ------------------------------------------------------------------------- motion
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


def _leg_turns(legs: int, v_top: float, total_m: float, rng: np.random.Generator) -> tuple:
    """Two turns per leg, ``(f0, f1, angle)`` in fractions of the drive's length; each angle
    (30-90 deg, random side) is cut so that ``v_top^2 kappa_max <= _MAX_LAT_ACCEL_MPS2``."""
    turns = []
    for i in range(legs):
        for a, b in ((0.12, 0.42), (0.52, 0.82)):
            f0, f1 = (i + a) / legs, (i + b) / legs
            cap = _MAX_LAT_ACCEL_MPS2 * (f1 - f0) * total_m / (2.0 * max(v_top, 1e-9) ** 2)
            angle = min(rng.uniform(np.pi / 6, np.pi / 2), cap)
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
    t_end = (params.n_frames - 1) / params.rate_hz
    dt = 1.0 / (params.rate_hz * _OVERSAMPLE)
    t = np.arange(params.n_frames * _OVERSAMPLE - _OVERSAMPLE + 1) * dt
    rest = min(params.rest_start_s, 0.3 * t_end)
    move = t_end - rest
    knots = _SPEED_KNOTS if params.legs == 1 else _leg_knots(params.legs)
    steep = max(abs(b[1] - a[1]) / (b[0] - a[0]) for a, b in zip(knots, knots[1:]))
    v_top = min(params.max_speed_mps, params.max_accel_mps2 * move / (1.875 * steep))
    v, dv = _speed(t, rest, move, v_top, knots)
    s = _cumtrapz(v, dt)
    if params.legs == 1:
        sign = rng.choice([-1.0, 1.0], size=2)
        turns = ((0.2, 0.5, sign[0] * rng.uniform(0.45, 0.65)),
                 (0.68, 0.95, sign[1] * rng.uniform(0.7, 0.95)))
    else:
        turns = _leg_turns(params.legs, v_top, max(s[-1], 1e-9), rng)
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
    if params.max_grade_pct > 0:
        terrain = _make_terrain(np.stack([x, y], axis=1), -params.imu_height_m,
                                params.max_grade_pct / 100.0, r_terrain)
        z, pitch, roll = _on_terrain(terrain, x, y, yaw, v_level, a_level, pitch, roll,
                                     params.imu_height_m)
    if params.max_bank_pct > 0:
        e = params.max_bank_pct / 100.0
        roll = roll - np.arctan(e * np.tanh(kappa * v_top**2 / (GRAVITY_MPS2 * e)))
    rpy = np.stack([roll, pitch, yaw], axis=1)
    rpy_dot = np.stack([np.gradient(roll, dt), np.gradient(pitch, dt), yaw_rate], axis=1)
    k = np.arange(params.n_frames) * _OVERSAMPLE
    R = rot_from_rpy(roll[k], pitch[k], yaw[k])
    p = np.stack([x[k], y[k], z[k]], axis=1)
    t_cam = T_cam = None
    if params.frame_jitter_std_s > 0:
        quarter = 0.25 / params.rate_hz
        t_cam = t[k] + np.clip(r_jitter.normal(0.0, params.frame_jitter_std_s, len(k)),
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


def _R_car_imu(params: SyntheticParams) -> np.ndarray:
    """(3, 3) the IMU's mounting in the car (``imu_mount_rpy_deg``)."""
    return rot_from_rpy(*np.radians(np.asarray(params.imu_mount_rpy_deg, dtype=float)))[0]


def imu_readings(motion: TrueMotion, params: SyntheticParams,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Measured ``(accel_mps2, gyro_radps)``, (N, 3) each, in the IMU's own axes (the car
    frame's turned by ``imu_mount_rpy_deg``)."""
    R = motion.T_level_imu[:, :3, :3]
    g = np.array([0.0, 0.0, -GRAVITY_MPS2])
    f_true = np.einsum("nji,nj->ni", R, motion.a_level_mps2 - g)
    omega = motion.omega_imu_radps
    if any(params.imu_mount_rpy_deg):
        R_car_imu = _R_car_imu(params)
        f_true, omega = f_true @ R_car_imu, omega @ R_car_imu  # R^T x, row-wise
    n = len(f_true)
    if params.imu in IMU_GRADES:
        da, dg = imu_errors(motion.t_s, IMU_GRADES[params.imu], params.imu_bias_tau_s, rng)
        return f_true + da, omega + dg
    accel = (f_true + rng.normal(0, params.accel_bias_mps2, 3)
             + rng.normal(0, params.accel_noise_mps2, (n, 3)))
    gyro = (omega + rng.normal(0, params.gyro_bias_radps, 3)
            + rng.normal(0, params.gyro_noise_radps, (n, 3)))
    return accel, gyro


def oxts_records(motion: TrueMotion, accel_mps2: np.ndarray, gyro_radps: np.ndarray,
                 params: SyntheticParams) -> np.ndarray:
    """(N, 30) OXTS records: true lla/attitude/velocity, measured accelerations and rates."""
    origin = np.array([params.origin_lat_deg, params.origin_lon_deg, params.origin_alt_m])
    lla = level_m_to_lla(motion.T_level_imu[:, :3, 3], origin)
    rpy = motion.rpy_rad.copy()
    rpy[:, 2] = wrap_angle(rpy[:, 2])
    v = motion.v_level_mps
    yaw = rpy[:, 2]
    vf = v[:, 0] * np.cos(yaw) + v[:, 1] * np.sin(yaw)
    vl = -v[:, 0] * np.sin(yaw) + v[:, 1] * np.cos(yaw)
    R_tilt = rot_from_rpy(rpy[:, 0], rpy[:, 1], np.zeros(len(rpy)))  # body -> yaw-only frame
    a_car, w_car = accel_mps2, gyro_radps
    if any(params.imu_mount_rpy_deg):  # forward/left/up are the car's axes
        R_car_imu = _R_car_imu(params)
        a_car, w_car = accel_mps2 @ R_car_imu.T, gyro_radps @ R_car_imu.T
    a_flu = np.einsum("nij,nj->ni", R_tilt, a_car)
    w_flu = np.einsum("nij,nj->ni", R_tilt, w_car)
    n = len(lla)
    status = np.tile([0.02, 0.01, 4.0, 10.0, 4.0, 4.0, 4.0], (n, 1))
    return np.column_stack([lla, rpy, v[:, 1], v[:, 0], vf, vl, v[:, 2], accel_mps2, a_flu,
                            gyro_radps, w_flu, status])


def wheel_speed(motion: TrueMotion, params: SyntheticParams,
                rng: np.random.Generator) -> np.ndarray:
    """(N,) measured forward speed (m/s) at the frame (OXTS) times: the true speed along
    the car's x axis times ``1 + speed_scale_error`` plus ``N(0, speed_noise_mps^2)``;
    0 where the car stands still."""
    R = motion.T_level_imu[:, :3, :3]
    v_fwd = np.einsum("nj,nj->n", R[:, :, 0], motion.v_level_mps)
    noise = rng.normal(0.0, params.speed_noise_mps, len(v_fwd))
    return np.where(np.abs(v_fwd) < 1e-6, 0.0,
                    v_fwd * (1.0 + params.speed_scale_error) + noise)


# ----------------------------------------------------------------------- scene, render
def synthetic_scene(params: SyntheticParams, rng: np.random.Generator) -> SyntheticScene:
    """Build the drive's motion, IMU readings and world (no files written)."""
    # the fifth child (the wheel speed) leaves the first four as they were
    r_motion, r_imu, r_world, r_noise, r_speed = rng.spawn(5)
    motion = simulate_motion(params, r_motion)
    accel, gyro = imu_readings(motion, params, r_imu)
    speed = wheel_speed(motion, params, r_speed)
    world = None
    if params.render_images:
        world = build_world(motion.path_xy_m, -params.imu_height_m, r_world,
                            params.texture_size_px, terrain=motion.terrain)
    return SyntheticScene(params, motion, accel, gyro, synthetic_T_cam0_imu(), world, r_noise,
                          speed)


def render_stereo(scene: SyntheticScene, k: int) -> tuple[np.ndarray, ...]:
    """Noise-free ``(left, right, depth_left_m)`` of frame ``k`` (float32 0..1, depth in m)."""
    p = scene.params
    T_w_c0 = scene.T_level_cam0[k]
    left, depth = render_view(scene.world, T_w_c0, p.K, p.image_size_px)
    T_w_c1 = T_w_c0 @ make_T(np.eye(3), np.array([p.baseline_m, 0.0, 0.0]))
    right, _ = render_view(scene.world, T_w_c1, p.K, p.image_size_px)
    return left, right, depth


def _to_u8(img: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    noisy = img * np.float32(255.0) + np.float32(std) * rng.standard_normal(img.shape,
                                                                            dtype=np.float32)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def written_T_cam0_imu(params: SyntheticParams, T_cam0_imu: np.ndarray) -> np.ndarray:
    """(4, 4) the ``T_cam0_imu`` the drive's files state: the true one with the camera
    yawed by ``calib_error_cam_imu_deg`` about the IMU's z axis, about its own centre."""
    if not params.calib_error_cam_imu_deg:
        return T_cam0_imu
    T_imu_cam = inv_T(T_cam0_imu)
    a = np.radians(params.calib_error_cam_imu_deg)
    R_z = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return inv_T(make_T(R_z @ T_imu_cam[:3, :3], T_imu_cam[:3, 3]))


def _write_calib(date_dir: Path, params: SyntheticParams, T_cam0_imu: np.ndarray) -> None:
    """The drive's ``calib_*.txt``, with the ``calib_error_*`` of ``params``."""
    K = params.K
    if params.calib_error_principal_px:
        K[:2, 2] += params.calib_error_principal_px
    P0 = np.hstack([K, np.zeros((3, 1))])
    P1 = P0.copy()
    baseline_m = params.baseline_m
    if params.calib_error_baseline_pct:
        baseline_m = baseline_m * (1.0 + params.calib_error_baseline_pct / 100.0)
    P1[0, 3] = -params.fx_px * baseline_m
    kitti.write_cam_to_cam(date_dir / "calib_cam_to_cam.txt", kitti.RectifiedCamCalib(
        params.image_size_px, P0, P1, np.eye(3)))
    # a KITTI-like velodyne in between: T_cam_velo @ T_velo_imu == T_cam0_imu
    T_velo_imu = make_T(np.eye(3), np.array([-0.81, 0.32, -0.80]))
    kitti.write_rigid_calib(date_dir / "calib_imu_to_velo.txt", T_velo_imu)
    kitti.write_rigid_calib(date_dir / "calib_velo_to_cam.txt",
                            written_T_cam0_imu(params, T_cam0_imu) @ inv_T(T_velo_imu))


def _write_frames(scene: SyntheticScene, frames: np.ndarray, rngs: list[np.random.Generator],
                  dirs: list[Path]) -> int:
    """Render, add sensor noise to and write the stereo PNGs of ``frames`` (a worker's
    share); ``rngs[i]`` is the noise stream of frame ``frames[i]``."""
    std = scene.params.image_noise_std
    for k, rng in zip(frames, rngs):
        k = int(k)
        left, right = render_stereo(scene, k)[:2]
        for d, img in zip(dirs, (left, right)):
            write_gray_png(d / "data" / f"{k:010d}.png", _to_u8(img, std, rng))
    return len(frames)


def _write_images(scene: SyntheticScene, dirs: list[Path], n_jobs: int,
                  progress: Callable[[int], None] | None) -> None:
    """Write frames 0..n-1 of both cameras with ``n_jobs`` processes.

    Rendering is deterministic and each frame's noise comes from its own child of the
    scene's noise stream, so the files do not depend on the worker count.
    """
    n_frames = scene.params.n_frames
    rngs = scene.noise_rng.spawn(n_frames)
    chunks = np.array_split(np.arange(n_frames), -(-n_frames // _CHUNK_FRAMES))
    tell = progress or (lambda n: None)
    if n_jobs <= 1 or n_frames < 8:
        for ks in chunks:
            _write_frames(scene, ks, [rngs[k] for k in ks], dirs)
            tell(len(ks))
        return
    from joblib import Parallel, delayed

    with Parallel(n_jobs=n_jobs, return_as="generator_unordered") as parallel:
        for n in parallel(delayed(_write_frames)(scene, ks, [rngs[k] for k in ks], dirs)
                          for ks in chunks):
            tell(n)


def generate_drive(out_dir: Path, params: SyntheticParams, rng: np.random.Generator,
                   n_jobs: int = 1, progress: Callable[[int], None] | None = None) -> None:
    """Write a complete KITTI-raw drive (calibration, OXTS, wheel speed, stereo images)
    under ``out_dir``.

    The same ``params`` and seed of ``rng`` give byte-identical files, whatever ``n_jobs``
    (processes that render the images). ``progress(n)`` is told each time ``n`` more
    stereo frames are written.
    """
    scene = synthetic_scene(params, rng)
    date_dir = Path(out_dir) / params.date
    drive_dir = date_dir / f"{params.date}_drive_{params.drive}_sync"
    drive_dir.mkdir(parents=True, exist_ok=True)
    _write_calib(date_dir, params, scene.T_cam0_imu)
    t0_ns = np.datetime64(params.start_time, "ns").astype(np.int64)
    t_ns = t0_ns + np.rint(scene.motion.t_s * 1e9).astype(np.int64)
    rec = oxts_records(scene.motion, scene.accel_mps2, scene.gyro_radps, params)
    kitti.write_oxts(drive_dir / "oxts", rec, t_ns)
    if scene.speed_mps is not None:
        write_speed(drive_dir / SPEED_FILE, t_ns, scene.speed_mps)
    if scene.world is None:
        return
    if scene.motion.t_cam_s is not None:
        t_ns = t0_ns + np.rint(scene.motion.t_cam_s * 1e9).astype(np.int64)
    if scene.motion.t_cam_s is not None or params.calib_error_cam_imu_deg:
        T = scene.T_level_cam0
        kitti.write_poses(drive_dir / CAMERA_POSES_FILE, inv_T(T[0]) @ T)
    dirs = [drive_dir / name for name in ("image_00", "image_01")]
    for d in dirs:
        (d / "data").mkdir(parents=True, exist_ok=True)
        kitti.write_raw_timestamps(d / "timestamps.txt", t_ns)
    _write_images(scene, dirs, n_jobs, progress)
