"""Rest detection, rest biases and accelerometer levelling of IMU samples.

Pure numpy: no files, no OpenCV, no Hydra.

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
With ``ImuParams.bias_test_prob`` a rest bias is kept only where it lies beyond its own noise
(:func:`bias_noise`, a chi-square test at that probability): over a few seconds a
navigation-grade gyro's mean rate is that noise, and subtracting it would add an error.
On KITTI the OXTS rates and accelerations are already bias-compensated by the RT3003, so the
rest biases are tiny (drive 0101: |b_g| ~ 1.5e-4 rad/s); what matters is the levelling.
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import rot_from_rpy
from odofuse.core.imu._windows import window_bounds, window_mean_std
from odofuse.core.types import ImuSamples
from odofuse.errors import ConfigError, FusionError

__all__ = ["detect_rest_interval", "rest_interval_from_seconds", "level_attitude",
           "estimate_bias", "bias_noise"]

_E_UP = np.array([0.0, 0.0, 1.0])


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
    lo, hi = window_bounds(t, window_s / 2.0)
    _, a_std = window_mean_std(imu.accel_mps2, lo, hi)
    g_mean, g_std = window_mean_std(imu.gyro_radps, lo, hi)
    g_mean = g_mean + imu.gyro_radps.mean(axis=0)  # undo the centring of window_mean_std
    still = (
        (a_std.max(axis=1) < accel_std_mps2)
        & (g_std.max(axis=1) < gyro_std_radps)
        & (np.linalg.norm(g_mean, axis=1) < gyro_max_radps)
    )
    i1 = len(t) if still.all() else int(np.argmin(still))
    if i1 < 2 or t[i1 - 1] - t[0] < min_rest_s:
        return None
    return 0, i1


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


def bias_noise(
    imu: ImuSamples, i0: int, i1: int, accel_bias_mps2: np.ndarray, gyro_bias_radps: np.ndarray,
    level: bool = True,
) -> tuple[float, float, float, float]:
    """How far rest biases lie from zero in units of their own noise.

    A bias averaged over ``N`` samples of white noise is known to ``std / sqrt(N)`` per axis
    (the std of the samples at rest). A navigation-grade IMU measured over a few seconds has
    a mean rate of that noise alone: subtracting it adds an error instead of removing one.

    Parameters
    ----------
    imu, i0, i1 : the samples and the rest interval ``i0 .. i1-1`` of :func:`estimate_bias`.
    accel_bias_mps2, gyro_bias_radps : (3,) its biases (IMU frame). level : as there: True,
        the accelerometer bias lies along gravity (1 degree of freedom); False, all 3 axes.

    Returns
    -------
    d2_accel, d2_gyro : squared Mahalanobis distance of each bias from zero (chi-square with
        1 (``level``) or 3 and 3 degrees of freedom when the bias is zero).
    sigma_accel_mps2, sigma_gyro_radps : the largest per-axis std of each mean.
    """
    n = i1 - i0
    if n < 2:
        raise FusionError(f"bias_noise: a rest interval of {n} samples has no spread")
    f, w = imu.accel_mps2[i0:i1], imu.gyro_radps[i0:i1]
    sig_g = np.maximum(w.std(axis=0, ddof=1), 1e-12) / np.sqrt(n)
    d2_g = float(np.sum((np.asarray(gyro_bias_radps) / sig_g) ** 2))
    if level:
        u = f.mean(axis=0)
        u = u / np.linalg.norm(u)
        sig_a = max(float((f @ u).std(ddof=1)), 1e-12) / np.sqrt(n)
        d2_a = float((np.asarray(accel_bias_mps2) @ u / sig_a) ** 2)
    else:
        sig_a_vec = np.maximum(f.std(axis=0, ddof=1), 1e-12) / np.sqrt(n)
        d2_a = float(np.sum((np.asarray(accel_bias_mps2) / sig_a_vec) ** 2))
        sig_a = float(sig_a_vec.max())
    return d2_a, d2_g, sig_a, float(sig_g.max())
