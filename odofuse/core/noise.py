"""Stochastic sensor-error processes and datasheet unit conversions (pure numpy).

* :func:`gauss_markov`: first-order Gauss-Markov sequence (exponentially correlated noise),
  the one primitive behind the synthetic IMU's bias random walk and the GPS's correlated
  errors.
* :data:`IMU_GRADES`: datasheet figures of three IMU classes (:class:`ImuGrade`) and
  :func:`imu_errors`, which turns one into per-sample accelerometer and gyro errors.
* Unit conversions of datasheet figures to SI (``deg/sqrt(h)`` -> ``rad/sqrt(s)``, ...).

Noise model of an IMU sample taken every ``dt`` (the usual discretisation, e.g. Kalibr's
"IMU noise model"): white noise of density ``N`` (unit/sqrt(Hz) = angle or velocity random
walk) has a per-sample std ``N / sqrt(dt)``; the bias is a turn-on constant plus a
first-order Gauss-Markov process whose std is the datasheet's bias instability and whose
correlation time is ``tau`` (Groves, *Principles of GNSS, Inertial, and Multisensor
Integrated Navigation Systems*, 2nd ed., 2013, sec. 4.4.3 and 14.2.6): over a drive much
shorter than ``tau`` it is a random walk of rate ``sigma sqrt(2 / tau)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from odofuse.errors import ConfigError

__all__ = [
    "STANDARD_GRAVITY_MPS2",
    "deg_per_sqrt_h_to_rad_per_sqrt_s",
    "deg_per_h_to_radps",
    "mps_per_sqrt_h_to_mps2_per_sqrt_hz",
    "milli_g_to_mps2",
    "density_to_sample_std",
    "gauss_markov",
    "ImuGrade",
    "IMU_GRADES",
    "imu_grade",
    "imu_errors",
    "chi2_quantile",
]

STANDARD_GRAVITY_MPS2 = 9.80665


def deg_per_sqrt_h_to_rad_per_sqrt_s(value: float) -> float:
    """Angle random walk ``deg/sqrt(h)`` -> ``rad/sqrt(s)`` (= rad/s/sqrt(Hz)): x pi/180 / 60."""
    return float(np.radians(value) / 60.0)


def deg_per_h_to_radps(value: float) -> float:
    """Rate ``deg/h`` (a gyro bias figure) -> ``rad/s``: x pi/180 / 3600."""
    return float(np.radians(value) / 3600.0)


def mps_per_sqrt_h_to_mps2_per_sqrt_hz(value: float) -> float:
    """Velocity random walk ``m/s/sqrt(h)`` -> ``m/s^2/sqrt(Hz)`` (= m/s/sqrt(s)): / 60."""
    return float(value) / 60.0


def milli_g_to_mps2(value: float) -> float:
    """Acceleration in milli-g -> m/s^2 (standard gravity 9.80665 m/s^2)."""
    return float(value) * 1e-3 * STANDARD_GRAVITY_MPS2


def density_to_sample_std(density_per_sqrt_hz: float, dt_s: float) -> float:
    """Per-sample std of white noise of density ``N`` (unit/sqrt(Hz)) sampled every ``dt_s``
    seconds (each sample the mean over its interval): ``N / sqrt(dt)``."""
    if not dt_s > 0:
        raise ConfigError(f"density_to_sample_std: dt_s must be > 0, got {dt_s}")
    return float(density_per_sqrt_hz) / float(np.sqrt(dt_s))


def gauss_markov(t_s: np.ndarray, sigma: float | np.ndarray, tau_s: float,
                 rng: np.random.Generator, dims: int = 1) -> np.ndarray:
    """A stationary first-order Gauss-Markov sequence sampled at the times ``t_s``.

    ``x_0 ~ N(0, sigma^2)``; ``x_{k+1} = phi_k x_k + sqrt(1 - phi_k^2) sigma w_k`` with
    ``phi_k = exp(-(t_{k+1} - t_k) / tau_s)``, ``w_k ~ N(0, 1)``: exact discretisation of
    ``dx/dt = -x / tau + w``, so ``E[x_j x_k] = sigma^2 exp(-|t_j - t_k| / tau)`` whatever
    the spacing of ``t_s``.

    Parameters
    ----------
    t_s : (N,) non-decreasing times (s). sigma : std (scalar or (dims,)), the process's unit.
    tau_s : correlation time (s), > 0 (``inf``: a random constant).
    rng : the only source of randomness. dims : columns of the output.

    Returns
    -------
    (N, dims) array.
    """
    t = np.asarray(t_s, dtype=float)
    if not tau_s > 0:
        raise ConfigError(f"gauss_markov: tau_s must be > 0, got {tau_s}")
    if len(t) > 1 and np.any(np.diff(t) < 0):
        raise ConfigError("gauss_markov: t_s must be non-decreasing")
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), (dims,))
    w = rng.standard_normal((len(t), dims))
    out = np.empty((len(t), dims))
    if len(t) == 0:
        return out
    phi = np.exp(-np.diff(t) / tau_s)
    drive = np.sqrt(1.0 - phi**2)
    out[0] = w[0]
    for k in range(1, len(t)):  # a linear recursion: cheap for the drives' few thousand samples
        out[k] = phi[k - 1] * out[k - 1] + drive[k - 1] * w[k]
    return out * sig


@dataclass(frozen=True)
class ImuGrade:
    """Datasheet error figures of an IMU class, in datasheet units.

    Attributes
    ----------
    name : key of :data:`IMU_GRADES`.
    gyro_arw_deg_per_sqrt_h : gyro angle random walk (white rate noise density).
    gyro_bias_instability_deg_per_h : gyro in-run bias instability (1 sigma).
    accel_vrw_mps_per_sqrt_h : accelerometer velocity random walk.
    accel_bias_instability_mg : accelerometer in-run bias instability (1 sigma, milli-g).
    gyro_turn_on_bias_deg_per_h, accel_turn_on_bias_mg : 1-sigma constant bias left at
        switch-on (after the maker's calibration); an assumption where the source says so.
    source : where the figures come from.
    """

    name: str
    gyro_arw_deg_per_sqrt_h: float
    gyro_bias_instability_deg_per_h: float
    accel_vrw_mps_per_sqrt_h: float
    accel_bias_instability_mg: float
    gyro_turn_on_bias_deg_per_h: float
    accel_turn_on_bias_mg: float
    source: str

    @property
    def gyro_density_radps_per_sqrt_hz(self) -> float:
        return deg_per_sqrt_h_to_rad_per_sqrt_s(self.gyro_arw_deg_per_sqrt_h)

    @property
    def accel_density_mps2_per_sqrt_hz(self) -> float:
        return mps_per_sqrt_h_to_mps2_per_sqrt_hz(self.accel_vrw_mps_per_sqrt_h)

    @property
    def gyro_bias_instability_radps(self) -> float:
        return deg_per_h_to_radps(self.gyro_bias_instability_deg_per_h)

    @property
    def accel_bias_instability_mps2(self) -> float:
        return milli_g_to_mps2(self.accel_bias_instability_mg)

    @property
    def gyro_turn_on_bias_radps(self) -> float:
        return deg_per_h_to_radps(self.gyro_turn_on_bias_deg_per_h)

    @property
    def accel_turn_on_bias_mps2(self) -> float:
        return milli_g_to_mps2(self.accel_turn_on_bias_mg)


#: IMU classes of the synthetic drive (``dataset.synthetic.imu.grade``).
#:
#: * ``oxts_rt3003``: navigation grade, KITTI's unit. OXTS RT3000-series datasheet
#:   (RT3000 v3): gyro bias stability 2 deg/h, angle random walk 0.2 deg/sqrt(h);
#:   accelerometer bias stability 2 ug, velocity random walk 0.005 m/s/sqrt(h). No turn-on
#:   bias: the RT's own filter outputs bias-compensated rates and accelerations (KITTI's
#:   OXTS records are such outputs).
#: * ``tactical_mems``: Analog Devices ADIS16488A datasheet (Rev. D, typical): gyro in-run
#:   bias stability 5.1 deg/h, ARW 0.26 deg/sqrt(h); accelerometer in-run bias stability
#:   0.07 mg, VRW 0.029 m/s/sqrt(h). Turn-on residual (assumed, after a start-up
#:   calibration): 36 deg/h (0.01 deg/s), 1 mg.
#: * ``consumer_mems``: Bosch BMI160 datasheet: gyro noise density 0.007 deg/s/sqrt(Hz)
#:   (ARW 0.42 deg/sqrt(h)), accelerometer noise density 180 ug/sqrt(Hz) (VRW 0.106
#:   m/s/sqrt(h)). Consumer datasheets give no bias instability: 10 deg/h and 0.1 mg are
#:   typical Allan-deviation minima of such parts (assumed); turn-on residual (assumed,
#:   after calibration; the datasheet's untrimmed offsets are +-3 deg/s, +-40 mg):
#:   360 deg/h (0.1 deg/s), 10 mg.
IMU_GRADES: Mapping[str, ImuGrade] = MappingProxyType({g.name: g for g in (
    ImuGrade("oxts_rt3003", 0.2, 2.0, 0.005, 0.002, 0.0, 0.0,
             "OXTS RT3000 v3 datasheet"),
    ImuGrade("tactical_mems", 0.26, 5.1, 0.029, 0.07, 36.0, 1.0,
             "ADIS16488A datasheet; turn-on residual assumed"),
    ImuGrade("consumer_mems", 0.42, 10.0, 0.106, 0.1, 360.0, 10.0,
             "BMI160 datasheet noise densities; bias figures assumed"),
)})


def imu_grade(name: str, key: str = "dataset.synthetic.imu.grade") -> ImuGrade:
    """The :class:`ImuGrade` called ``name``; ConfigError naming ``key`` and the choices."""
    if name not in IMU_GRADES:
        raise ConfigError(f"{key}: unknown IMU grade {name!r}; allowed: custom, "
                          + ", ".join(IMU_GRADES))
    return IMU_GRADES[name]


def imu_errors(t_s: np.ndarray, grade: ImuGrade, bias_tau_s: float,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Additive accelerometer and gyro errors of a ``grade`` IMU sampled at ``t_s``.

    Per axis: white noise of the grade's density (``N / sqrt(dt)`` per sample, ``dt`` the
    median sample interval), a turn-on constant ``N(0, turn_on^2)`` and a first-order
    Gauss-Markov bias of std = bias instability and correlation time ``bias_tau_s``.

    Returns
    -------
    ``(accel_err_mps2 (N, 3), gyro_err_radps (N, 3))`` in the IMU frame.
    """
    t = np.asarray(t_s, dtype=float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    r_white, r_const, r_bias = rng.spawn(3)
    white = r_white.standard_normal((len(t), 6)) * np.repeat(
        [density_to_sample_std(grade.accel_density_mps2_per_sqrt_hz, dt),
         density_to_sample_std(grade.gyro_density_radps_per_sqrt_hz, dt)], 3)
    const = r_const.standard_normal(6) * np.repeat(
        [grade.accel_turn_on_bias_mps2, grade.gyro_turn_on_bias_radps], 3)
    bias = gauss_markov(t, np.repeat([grade.accel_bias_instability_mps2,
                                      grade.gyro_bias_instability_radps], 3),
                        bias_tau_s, r_bias, dims=6)
    err = white + const + bias
    return err[:, :3], err[:, 3:]


def chi2_quantile(prob: float, dof: int) -> float:
    """The ``prob`` quantile of the chi-square distribution with ``dof`` degrees of freedom.

    The gate threshold of a ``dof``-dimensional normalised innovation; equal to
    ``scipy.stats.chi2.ppf(prob, dof)`` (which computes it the same way,
    ``2 * gammaincinv(dof / 2, prob)``) without importing ``scipy.stats`` (0.7 s of every
    process's start on this project's machine).
    """
    from scipy.special import gammaincinv

    if not 0.0 < prob < 1.0 or dof < 1:
        raise ConfigError(f"chi2_quantile: need 0 < prob < 1 and dof >= 1, got {prob}, {dof}")
    return float(2.0 * gammaincinv(0.5 * dof, prob))
