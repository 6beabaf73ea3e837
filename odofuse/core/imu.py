"""IMU strapdown dead reckoning (thesis ch. 4), with rest-bias calibration and a stated start.

Pure numpy/scipy: no files, no OpenCV, no Hydra.

Frames and conventions
----------------------
* Body ``"imu"``: KITTI OXTS axes, x forward, y left, z up. The accelerometer measures the
  specific force ``f = R_level_imu^T (a_level + g e_up) + b_a``: +9.81 m/s^2 on z at rest.
* Navigation frame ``"level"``: ENU axes, origin at the dataset's first fix.
* Attitude ``R_level_imu``; Euler angles through ``odofuse.core.geometry.rpy_from_rot``
  (KITTI order ``Rz(yaw) Ry(pitch) Rx(roll)``).
* Mounting (``ImuParams.mounting``, :func:`imu_mounting`): an IMU turned in the car has its
  samples turned into the car frame first (:mod:`odofuse.core.mounting`), so that ``"imu"``
  above is the car's frame (x along the direction of travel) for everything after.

Integration (``ImuParams.integration``)
---------------------------------------
Between samples ``k`` and ``k+1`` (``dt_k = t_{k+1} - t_k``, the real time step, not a fixed
0.1 s):

* attitude: ``R_{k+1} = R_k exp(0.5 (w_k + w_{k+1}) dt_k - b_g dt_k)`` (body rates, SO(3)
  exponential, trapezoid on the rates);
* acceleration in the level frame: ``a_k = R_k (f_k - b_a) - g e_up`` (the attitude rotates
  the specific force, then gravity is removed in the level frame);
* velocity: ``v_{k+1} = v_k + 0.5 (a_k + a_{k+1}) dt_k`` (thesis);
* position: ``"trapezoid"`` (default) ``p_{k+1} = p_k + 0.5 (v_k + v_{k+1}) dt_k``, exact for
  constant acceleration; ``"thesis"`` ``p_{k+1} = p_k + v_{k+1} dt_k`` as in
  thesis ch. 4 (biased by ``0.5 a dt^2`` per step).

Biases (``ImuParams.bias``)
---------------------------
``"rest"``: over the initial interval at rest, the gyro bias is the mean rate, and the
accelerometer bias is the mean specific force minus gravity as seen in the levelled body
frame. From one static attitude only the component of the accelerometer bias along gravity is
observable (the horizontal part is indistinguishable from a tilt and goes into roll/pitch);
the thesis's "mean of readings at rest subtracted" with a level frame assumed
(``ImuParams.level=False``) instead calls the tilt a bias. ``"none"``: zero biases. An
auto-detected rest interval is rejected when the GPS moves during it (constant velocity looks
like rest to an IMU); with no rest interval the biases are zero and ``bias_detail`` says so.
On KITTI the OXTS rates and accelerations are already bias-compensated by the RT3003, so the
rest biases are tiny (drive 0101: |b_g| ~ 1.5e-4 rad/s); what matters is the levelling.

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

from dataclasses import dataclass, field

import numpy as np

from odofuse.core.geometry import (
    circular_mean,
    make_T,
    rot_from_rpy,
    rot_z,
    rpy_from_rot,
    so3_exp,
    wrap_angle,
)
from odofuse.core.gnss import course_over_ground
from odofuse.core.mounting import Mounting, estimate_mounting, given_mounting
from odofuse.core.types import GpsFixes, ImuSamples, Trajectory
from odofuse.errors import ConfigError, FusionError, MissingDataError

__all__ = [
    "ImuParams",
    "InitialState",
    "DeadReckoning",
    "hold_filled_samples",
    "detect_rest_interval",
    "rest_interval_from_seconds",
    "gps_speed_over",
    "level_attitude",
    "gps_noise_m",
    "gps_heading",
    "align_in_motion",
    "estimate_bias",
    "initial_state",
    "integrate_imu",
    "dead_reckon",
    "run_dead_reckoning",
    "imu_mounting",
]

_E_UP = np.array([0.0, 0.0, 1.0])


def _choice(value: str, allowed: tuple[str, ...], key: str) -> None:
    if value not in allowed:
        raise ConfigError(f"{key}: unknown value {value!r}; allowed: {', '.join(allowed)}")


def _positive(value: float, key: str, allow_zero: bool = False) -> None:
    ok = np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError(f"{key}: must be a finite number {'>=' if allow_zero else '>'} 0,"
                          f" got {value!r}")


@dataclass(frozen=True)
class ImuParams:
    """IMU dead-reckoning parameters (config group ``imu``).

    Attributes
    ----------
    bias : ``"rest"`` (estimate from the initial rest interval) or ``"none"``.
    rest_s : seconds at the start used as the rest interval; ``None`` = auto-detect
        (:func:`detect_rest_interval`).
    init_source : ``"gps"`` (default), ``"ground_truth"`` (only when asked) or ``"rest"``.
    gravity_mps2 : magnitude of gravity removed in the level frame.
    integration : ``"trapezoid"`` (velocity and position) or ``"thesis"`` (position by
        ``p += v dt``); see the module docstring.
    rest_window_s, rest_accel_std_mps2, rest_gyro_std_radps, rest_gyro_max_radps,
    rest_min_s : rest detection (window width; thresholds on the per-axis standard deviation
        of the specific force and rate in the window, and on the mean rate; shortest
        interval accepted).
    rest_max_gps_speed_mps : an auto-detected rest interval is rejected when the GPS fixes
        inside it move faster than this (a smooth drive at constant velocity looks like rest
        to an IMU).
    level_window_s : seconds of accelerometer averaged for levelling when there is no rest.
    level : roll/pitch from accelerometer levelling (True) or assumed zero, as the thesis
        (False; the rest bias then also absorbs the tilt: mean at rest minus ``g e_z``).
    gps_window_s : seconds of GPS fixes fitted for the initial position and velocity.
    course_window_s, min_speed_mps : course-over-ground fit window and the speed above which
        a fix's course enters the heading estimate (:func:`gps_heading`).
    heading_horizon_s : seconds after the first such fix over which their courses are
        combined (carried back to the first sample by the gyro).
    motion_align : in-motion alignment when the drive does not start at rest
        (:func:`align_in_motion`): roll/pitch from the accelerometer minus the acceleration
        the GPS track shows, with heading, position and velocity, in one least-squares fit.
    align_window_s : seconds of fixes that fit uses.
    align_tilt_prior_rad : prior std of the roll/pitch correction of that fit (about the
        levelling of the first ``level_window_s``); it keeps short drives on the levelling.
    mounting : the IMU's rotation in the car (:mod:`odofuse.core.mounting`): ``"given"``
        (``mount_rpy_deg``; zero: the IMU's axes are the car's) or ``"estimate"`` (from
        gravity, the GPS course and the non-holonomic constraint,
        :func:`odofuse.core.mounting.estimate_mounting`). The samples are turned into the
        car frame before anything else uses them.
    mount_rpy_deg : roll, pitch, yaw (deg) of ``R_car_imu`` with ``mounting="given"``.
    mount_window_s : seconds per window of the estimate's attitude fit.
    mount_min_speed_mps : speed above which the direction of travel enters the estimate.
    """

    bias: str = "rest"
    rest_s: float | None = None
    init_source: str = "gps"
    gravity_mps2: float = 9.81
    integration: str = "trapezoid"
    rest_window_s: float = 1.0
    rest_accel_std_mps2: float = 0.08
    rest_gyro_std_radps: float = 0.003
    rest_gyro_max_radps: float = 0.005
    rest_min_s: float = 1.0
    rest_max_gps_speed_mps: float = 2.0
    level: bool = True
    level_window_s: float = 2.0
    gps_window_s: float = 2.0
    course_window_s: float = 4.0
    min_speed_mps: float = 1.0
    heading_horizon_s: float = 30.0
    motion_align: bool = True
    align_window_s: float = 15.0
    align_tilt_prior_rad: float = 0.02
    mounting: str = "given"
    mount_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_window_s: float = 30.0
    mount_min_speed_mps: float = 2.0

    def __post_init__(self) -> None:
        _choice(self.bias, ("rest", "none"), "imu.bias")
        _choice(self.init_source, ("gps", "ground_truth", "rest"), "imu.init_source")
        _choice(self.integration, ("trapezoid", "thesis"), "imu.integration")
        _choice(self.mounting, ("given", "estimate"), "imu.mounting")
        mount = np.asarray(self.mount_rpy_deg, dtype=float)
        if mount.shape != (3,) or not np.all(np.isfinite(mount)) or np.any(np.abs(mount) > 180):
            raise ConfigError(f"imu.mount_rpy_deg: need [roll, pitch, yaw] in degrees within "
                              f"+-180, got {self.mount_rpy_deg!r}")
        if self.rest_s is not None:
            _positive(self.rest_s, "imu.rest_s")
        for key in ("gravity_mps2", "rest_window_s", "rest_accel_std_mps2",
                    "rest_gyro_std_radps", "rest_gyro_max_radps", "rest_min_s",
                    "rest_max_gps_speed_mps",
                    "level_window_s", "gps_window_s", "course_window_s",
                    "heading_horizon_s", "align_window_s", "align_tilt_prior_rad",
                    "mount_window_s", "mount_min_speed_mps"):
            _positive(getattr(self, key), f"imu.{key}")
        _positive(self.min_speed_mps, "imu.min_speed_mps", allow_zero=True)


@dataclass(frozen=True)
class InitialState:
    """Navigation state at the first IMU sample, and where it came from.

    Attributes
    ----------
    p_level_m : (3,) position of the IMU in the level frame (m).
    v_level_mps : (3,) velocity in the level frame (m/s).
    R_level_imu : (3, 3) attitude.
    source : ``"gps"``, ``"ground_truth"`` or ``"rest"`` (the stated source).
    detail : how each part was obtained (for the run's manifest).
    yaw_sigma_rad : std of the initial heading (rad) where the source estimated it (GPS
        course, in-motion alignment); None: not stated (an estimator uses its own prior).
    gps_used_s : seconds of GPS fixes, from the first sample, that the state was made from
        (the latest fix its course fits, alignment or position fit read; 0 for a source
        other than ``"gps"``). A model without GPS in its name uses no fix after it.
    """

    p_level_m: np.ndarray
    v_level_mps: np.ndarray
    R_level_imu: np.ndarray
    source: str
    detail: str = ""
    yaw_sigma_rad: float | None = None
    gps_used_s: float = 0.0

    def __post_init__(self) -> None:
        for name, shape in (("p_level_m", (3,)), ("v_level_mps", (3,)), ("R_level_imu", (3, 3))):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != shape or not np.all(np.isfinite(arr)):
                raise FusionError(f"InitialState.{name}: expected finite {shape}, got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        R = self.R_level_imu
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise FusionError("InitialState.R_level_imu is not a rotation matrix")
        if self.yaw_sigma_rad is not None:
            ys = float(self.yaw_sigma_rad)
            if not (np.isfinite(ys) and ys > 0):
                raise FusionError(f"InitialState.yaw_sigma_rad: must be finite > 0, got {ys}")
            object.__setattr__(self, "yaw_sigma_rad", ys)


@dataclass(frozen=True)
class DeadReckoning:
    """Result of :func:`run_dead_reckoning`.

    Attributes
    ----------
    trajectory : ``T_level_imu`` track, one pose per IMU sample.
    v_level_mps : (N, 3) velocity in the level frame (m/s).
    init : the initial state used.
    accel_bias_mps2, gyro_bias_radps : (3,) biases subtracted.
    rest : ``(i0, i1)`` sample range used as rest (``i1`` exclusive), or ``None``.
    bias_detail : how the biases were obtained.
    mounting : the IMU's rotation in the car frame the samples were turned into
        (:func:`imu_mounting`), or None when not stated.
    """

    trajectory: Trajectory
    v_level_mps: np.ndarray
    init: InitialState
    accel_bias_mps2: np.ndarray
    gyro_bias_radps: np.ndarray
    rest: tuple[int, int] | None = field(default=None)
    bias_detail: str = ""
    mounting: Mounting | None = None


def _window_bounds(t_s: np.ndarray, half_window_s: float) -> tuple[np.ndarray, np.ndarray]:
    tol = 1e-9 * max(1.0, float(abs(t_s[-1] - t_s[0])))
    lo = np.searchsorted(t_s, t_s - half_window_s - tol, side="left")
    hi = np.searchsorted(t_s, t_s + half_window_s + tol, side="right")
    return lo, hi


def _window_mean_std(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, ...]:
    """Mean and population std of ``x`` (N, D) over index windows ``[lo, hi)`` (prefix sums)."""
    x = x - x.mean(axis=0)  # better conditioned sums
    c1 = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    c2 = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x * x, axis=0)])
    n = (hi - lo)[:, None].astype(float)
    mean = (c1[hi] - c1[lo]) / n
    var = np.maximum((c2[hi] - c2[lo]) / n - mean**2, 0.0)
    return mean, np.sqrt(var)


def detect_rest_interval(
    imu: ImuSamples,
    window_s: float = 1.0,
    accel_std_mps2: float = 0.08,
    gyro_std_radps: float = 0.003,
    gyro_max_radps: float = 0.005,
    min_rest_s: float = 1.0,
) -> tuple[int, int] | None:
    """The initial interval during which the vehicle stands still, from IMU variance.

    A sample is still when, in the window of width ``window_s`` centred on it, every axis of
    the specific force has a standard deviation below ``accel_std_mps2``, every axis of the
    rate a standard deviation below ``gyro_std_radps`` and a mean magnitude below
    ``gyro_max_radps``. The centred window makes the end conservative: samples within half a
    window before the vehicle moves are already not still.

    Parameters
    ----------
    imu : IMU samples (at least two).

    Returns
    -------
    ``(0, i1)``: samples ``0 .. i1-1`` are at rest, spanning at least ``min_rest_s`` seconds;
    ``None`` when the vehicle does not start at rest.
    """
    t = imu.t_s
    if len(t) < 2:
        return None
    lo, hi = _window_bounds(t, window_s / 2.0)
    _, a_std = _window_mean_std(imu.accel_mps2, lo, hi)
    g_mean, g_std = _window_mean_std(imu.gyro_radps, lo, hi)
    g_mean = g_mean + imu.gyro_radps.mean(axis=0)  # undo the centring of _window_mean_std
    still = (
        (a_std.max(axis=1) < accel_std_mps2)
        & (g_std.max(axis=1) < gyro_std_radps)
        & (np.linalg.norm(g_mean, axis=1) < gyro_max_radps)
    )
    i1 = len(t) if still.all() else int(np.argmin(still))
    if i1 < 2 or t[i1 - 1] - t[0] < min_rest_s:
        return None
    return 0, i1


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


def hold_filled_samples(imu: ImuSamples, filled: np.ndarray) -> ImuSamples:
    """Samples with every filled-in record replaced by the nearest real one.

    A logger that lost packets and filled the records in (KITTI OXTS modes ``-1``) leaves
    readings that measure nothing; dead reckoning over them would integrate made-up turns
    and accelerations (records 0-11 of KITTI 2011_09_30_drive_0020: 28 mrad of yaw). Each
    filled sample takes the readings of the last real sample before it, or of the first
    one after it at the start of the drive: constant motion across the gap.

    Parameters
    ----------
    imu : (N,) samples (IMU frame, m/s^2 and rad/s). filled : (N,) bool.

    Raises
    ------
    ValueError : ``filled`` has the wrong shape, or every sample is filled.
    """
    filled = np.asarray(filled, dtype=bool)
    if filled.shape != (len(imu),):
        raise FusionError(f"hold_filled_samples: filled has shape {filled.shape}, expected "
                          f"({len(imu)},)")
    if not filled.any():
        return imu
    if filled.all():
        raise MissingDataError("hold_filled_samples: every IMU record is filled in by the "
                               "logger (no real sample)")
    idx = np.where(filled, -1, np.arange(len(imu)))
    prev = np.maximum.accumulate(idx)
    first_real = int(np.argmax(~filled))
    src = np.where(prev < 0, first_real, prev)
    return ImuSamples(t_s=imu.t_s, accel_mps2=imu.accel_mps2[src].copy(),
                      gyro_radps=imu.gyro_radps[src].copy())


def rest_interval_from_seconds(imu: ImuSamples, rest_s: float) -> tuple[int, int]:
    """``(0, i1)`` covering the samples with ``t - t0 <= rest_s`` (at least two samples)."""
    i1 = int(np.searchsorted(imu.t_s - imu.t_s[0], rest_s, side="right"))
    if i1 < 2:
        raise ConfigError(f"imu.rest_s: {rest_s} s covers fewer than two IMU samples")
    return 0, min(i1, len(imu))


def level_attitude(f_imu_mps2: np.ndarray, yaw_rad: float = 0.0) -> np.ndarray:
    """Attitude whose roll and pitch put the mean specific force along the level up axis.

    For ``R = Rz(yaw) Ry(pitch) Rx(roll)`` at rest ``f = R^T g e_up = g (-sin p, cos p sin r,
    cos p cos r)``, hence ``roll = atan2(f_y, f_z)``, ``pitch = atan2(-f_x, hypot(f_y, f_z))``.

    Parameters
    ----------
    f_imu_mps2 : (3,) mean specific force in the IMU frame (m/s^2).
    yaw_rad : heading to put in (levelling does not observe it).

    Returns
    -------
    (3, 3) ``R_level_imu``.
    """
    fx, fy, fz = np.asarray(f_imu_mps2, dtype=float)
    roll = np.arctan2(fy, fz)
    pitch = np.arctan2(-fx, np.hypot(fy, fz))
    return rot_from_rpy(roll, pitch, yaw_rad)[0]


def estimate_bias(
    imu: ImuSamples, i0: int, i1: int, gravity_mps2: float = 9.81, level: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Biases and levelled attitude from samples ``i0 .. i1-1`` taken at rest.

    Parameters
    ----------
    level : True: roll/pitch from the gravity direction; False: the IMU is assumed level
        (thesis), so the accelerometer bias is the mean minus ``g e_z``.

    Returns
    -------
    accel_bias_mps2 : (3,) mean specific force minus ``R_level_imu0^T g e_up`` (IMU frame);
        along gravity only when ``level``, see the module docstring.
    gyro_bias_radps : (3,) mean rate (IMU frame).
    R_level_imu0 : (3, 3) roll/pitch from the gravity direction (identity if not ``level``),
        yaw 0.
    """
    if not 0 <= i0 < i1 <= len(imu):
        raise FusionError(f"estimate_bias: bad rest range ({i0}, {i1}) for {len(imu)} samples")
    f_mean = imu.accel_mps2[i0:i1].mean(axis=0)
    R0 = level_attitude(f_mean) if level else np.eye(3)
    accel_bias = f_mean - gravity_mps2 * (R0.T @ _E_UP)
    gyro_bias = imu.gyro_radps[i0:i1].mean(axis=0)
    return accel_bias, gyro_bias, R0


def integrate_imu(
    t_s: np.ndarray,
    accel_mps2: np.ndarray,
    gyro_radps: np.ndarray,
    R_level_imu0: np.ndarray,
    v_level_mps0: np.ndarray,
    p_level_m0: np.ndarray,
    gravity_mps2: float = 9.81,
    integration: str = "trapezoid",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Strapdown integration of bias-corrected samples (see the module docstring).

    Parameters
    ----------
    t_s : (N,) seconds. accel_mps2 : (N, 3) specific force, IMU frame, biases removed.
    gyro_radps : (N, 3) body rates, biases removed.
    R_level_imu0, v_level_mps0, p_level_m0 : state at ``t_s[0]``.

    Returns
    -------
    R_level_imu (N, 3, 3), v_level_mps (N, 3), p_level_m (N, 3).
    """
    _choice(integration, ("trapezoid", "thesis"), "imu.integration")
    t = np.asarray(t_s, dtype=float)
    f = np.asarray(accel_mps2, dtype=float)
    w = np.asarray(gyro_radps, dtype=float)
    dt = np.diff(t)
    dR = so3_exp(0.5 * (w[:-1] + w[1:]) * dt[:, None])
    R = np.empty((len(t), 3, 3))
    R[0] = R_level_imu0
    for k in range(len(dt)):
        R[k + 1] = R[k] @ dR[k]
    a = np.einsum("nij,nj->ni", R, f) - gravity_mps2 * _E_UP
    dv = 0.5 * (a[:-1] + a[1:]) * dt[:, None]
    v = np.concatenate([np.zeros((1, 3)), np.cumsum(dv, axis=0)]) + v_level_mps0
    if integration == "trapezoid":
        dp = 0.5 * (v[:-1] + v[1:]) * dt[:, None]
    else:
        dp = v[1:] * dt[:, None]
    p = np.concatenate([np.zeros((1, 3)), np.cumsum(dp, axis=0)]) + p_level_m0
    return R, v, p


def _integrate(
    imu: ImuSamples, init: InitialState, accel_bias_mps2: np.ndarray,
    gyro_bias_radps: np.ndarray, params: ImuParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return integrate_imu(
        imu.t_s,
        imu.accel_mps2 - np.asarray(accel_bias_mps2, dtype=float),
        imu.gyro_radps - np.asarray(gyro_bias_radps, dtype=float),
        init.R_level_imu, init.v_level_mps, init.p_level_m,
        params.gravity_mps2, params.integration,
    )


def dead_reckon(
    imu: ImuSamples,
    init: InitialState,
    accel_bias_mps2: np.ndarray,
    gyro_bias_radps: np.ndarray,
    params: ImuParams,
) -> Trajectory:
    """IMU-only track from ``init`` (see the module docstring for the equations).

    Parameters
    ----------
    imu : samples in the IMU frame. init : state at ``imu.t_s[0]``.
    accel_bias_mps2, gyro_bias_radps : (3,) biases subtracted from every sample.
    params : gravity and integration scheme.

    Returns
    -------
    ``Trajectory(imu.t_s, T_level_imu, world="level", body="imu")``.
    """
    R, _, p = _integrate(imu, init, accel_bias_mps2, gyro_bias_radps, params)
    return Trajectory(imu.t_s, make_T(R, p), world="level", body="imu")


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


def _window_mean_1d(t_s: np.ndarray, x: np.ndarray, half_window_s: float) -> np.ndarray:
    lo, hi = _window_bounds(t_s, half_window_s)
    mean, _ = _window_mean_std(x[:, None], lo, hi)
    return mean[:, 0] + x.mean()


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
    fixed speed); their estimates are combined by a circular mean weighted by
    ``1 / sigma_k^2``, ``sigma_k = sigma_v / speed_k`` (``sigma_v``: the course fit's
    velocity std from the fixes' noise, :func:`gps_noise_m`). Assumes the car drives
    forward (course = heading, no side slip).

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
    yaw_c, v = course_over_ground(gps.t_s, gps.p_enu_m, W, 0.0)
    speed = np.hypot(v[:, 0], v[:, 1])
    half = W / 2.0
    margin = np.minimum(gps.t_s - gps.t_s[0], gps.t_s[-1] - gps.t_s)
    inside = (gps.t_s >= imu.t_s[0]) & (gps.t_s <= imu.t_s[-1])
    fast = inside & np.isfinite(speed) & (speed >= params.min_speed_mps)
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
    yaw_rel_w = _window_mean_1d(imu.t_s, yaw_rel, half)
    yaw_rel_k = np.interp(gps.t_s[ok], imu.t_s, yaw_rel_w)
    delta = wrap_angle(yaw_c[ok] - yaw_rel_k)
    sigma_gps = gps_noise_m(gps)
    n_win = max(2.0, W * float(np.median(1.0 / np.diff(gps.t_s)))) if len(gps) > 1 else 2.0
    sigma_v = (sigma_gps * np.sqrt(12.0 / (n_win * W * W))) if np.isfinite(sigma_gps) else 0.2
    w = speed[ok] ** 2
    yaw0 = float(circular_mean(delta, w))
    t_used = gps.t_s[ok]
    n_indep = 1.0 + (t_used[-1] - t_used[0]) / W
    sigma_fit = max(sigma_v, 1e-3) / np.sqrt(w.sum() / len(w)) / np.sqrt(n_indep)
    spread = float(np.sqrt(np.sum(w * wrap_angle(delta - yaw0) ** 2) / w.sum()))
    sigma = float(np.clip(max(sigma_fit, spread / np.sqrt(n_indep)), 2e-3, np.pi))
    t_last = float(gps.t_s[gps.t_s <= t_used[-1] + half + 1e-9][-1])
    return yaw0, sigma, (f"heading from GPS course at t={t_used[0] - imu.t_s[0]:.2f}-"
                         f"{t_used[-1] - imu.t_s[0]:.2f} s ({len(t_used)} fixes, "
                         f"sigma {np.degrees(sigma):.1f} deg)"), t_last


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
                                np.zeros(3), np.zeros(3), g, params.integration)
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
    R_rel, _, _ = _integrate(imu, zero, b_a, b_g, params)
    yaw0, yaw_sigma, how_yaw, t_heading = gps_heading(imu, gps, R_rel, params)
    R0 = rot_z(yaw0)[0] @ R_lev
    aligned = None
    if params.motion_align and not at_rest and params.level:
        aligned = align_in_motion(imu, gps, R0, b_a, b_g, params, yaw_sigma)
    if aligned is not None:
        R0, p0, v0, yaw_sigma, how_pv = aligned
        t_pv = min(_first_fix_s(imu, gps) + params.align_window_s, float(imu.t_s[-1]))
    else:
        _, _, d = _integrate(imu, InitialState(np.zeros(3), np.zeros(3), R0, "gps"), b_a, b_g,
                             params)
        p0, v0, how_pv = _gps_position_velocity(imu, gps, d, at_rest, params.gps_window_s)
        t_pv = _first_fix_s(imu, gps) + params.gps_window_s
    t_used = min(max(t_heading, t_pv), float(gps.t_s[-1]))
    return InitialState(p0, v0, R0, "gps", f"{detail}; {how_yaw}; {how_pv}", yaw_sigma,
                        gps_used_s=max(0.0, t_used - float(imu.t_s[0])))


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


def _rest_and_bias(
    imu: ImuSamples, params: ImuParams, gps: GpsFixes | None
) -> tuple[tuple[int, int] | None, np.ndarray, np.ndarray, str]:
    rest: tuple[int, int] | None
    if params.rest_s is not None:
        rest = rest_interval_from_seconds(imu, params.rest_s)
        how = f"rest: first {params.rest_s} s (configured)"
    else:
        rest = detect_rest_interval(
            imu, params.rest_window_s, params.rest_accel_std_mps2, params.rest_gyro_std_radps,
            params.rest_gyro_max_radps, params.rest_min_s)
        how = "rest: none detected" if rest is None else (
            f"rest: detected, {imu.t_s[rest[1] - 1] - imu.t_s[0]:.2f} s")
        if rest is not None and gps is not None and len(gps) > 0:
            speed = gps_speed_over(gps, imu.t_s[rest[0]], imu.t_s[rest[1] - 1])
            if speed > params.rest_max_gps_speed_mps:
                rest, how = None, f"rest: rejected, GPS speed {speed:.1f} m/s"
    if params.bias == "none" or rest is None:
        why = "bias=none" if params.bias == "none" else "no rest interval"
        return rest, np.zeros(3), np.zeros(3), f"{how}; biases zero ({why})"
    b_a, b_g, _ = estimate_bias(imu, rest[0], rest[1], params.gravity_mps2, params.level)
    return rest, b_a, b_g, f"{how}; biases from the rest interval"


def run_dead_reckoning(
    imu: ImuSamples,
    params: ImuParams,
    gps: GpsFixes | None = None,
    ground_truth: Trajectory | None = None,
    v_enu_mps: np.ndarray | None = None,
) -> DeadReckoning:
    """The IMU step: rest detection, biases, initial state, dead reckoning.

    ``bias="rest"`` with no rest interval (a drive that starts in motion) falls back to zero
    biases; :attr:`DeadReckoning.bias_detail` says so. Ground truth is used only when
    ``params.init_source == "ground_truth"``.
    """
    rest, b_a, b_g, bias_detail = _rest_and_bias(imu, params, gps)
    use_gt = params.init_source == "ground_truth"
    init = initial_state(
        imu, params, gps=gps, ground_truth=ground_truth if use_gt else None,
        v_enu_mps=v_enu_mps if use_gt else None, rest=rest,
        accel_bias_mps2=b_a, gyro_bias_radps=b_g)
    R, v, p = _integrate(imu, init, b_a, b_g, params)
    traj = Trajectory(imu.t_s, make_T(R, p), world="level", body="imu")
    v.setflags(write=False)
    return DeadReckoning(traj, v, init, b_a, b_g, rest, bias_detail)


def imu_mounting(imu: ImuSamples, params: ImuParams, gps: GpsFixes | None = None) -> Mounting:
    """The IMU's rotation in the car frame (``params.mounting``).

    ``"given"``: ``params.mount_rpy_deg``. ``"estimate"``: rest interval and biases of the
    samples as they are, roll/pitch levelling and a course heading as the first guess, then
    :func:`odofuse.core.mounting.estimate_mounting` (the IMU's heading is fitted to the
    accelerations the GPS track shows, so the guess's assumption of no mounting yaw does
    not stay in the result).

    Raises
    ------
    MissingDataError : ``"estimate"`` without GPS fixes, or with too few of them.
    """
    if params.mounting == "given":
        return given_mounting(params.mount_rpy_deg)
    if gps is None or len(gps) < 8:
        raise MissingDataError("imu.mounting=estimate needs GPS fixes (the sensor set needs "
                               "gps, or set imu.mounting=given)")
    rest, b_a, b_g, _ = _rest_and_bias(imu, params, gps)
    at_rest = rest is not None and rest[0] == 0
    if at_rest:
        assert rest is not None  # at_rest says so
        f = imu.accel_mps2[rest[0]:rest[1]].mean(axis=0) - b_a
    else:
        n = max(1, int(np.searchsorted(imu.t_s - imu.t_s[0], params.level_window_s, "right")))
        f = imu.accel_mps2[:n].mean(axis=0) - b_a
    R_lev = level_attitude(f)
    zero = InitialState(np.zeros(3), np.zeros(3), R_lev, "gps")
    R_rel, _, _ = _integrate(imu, zero, b_a, b_g, params)
    yaw0, _, _, _ = gps_heading(imu, gps, R_rel, params)
    sigma = gps_noise_m(gps)
    return estimate_mounting(
        imu, gps, rest, b_a, b_g, sigma if np.isfinite(sigma) else 1.0,
        params.mount_window_s, params.mount_min_speed_mps, params.gravity_mps2,
        rot_z(yaw0)[0] @ R_lev)
