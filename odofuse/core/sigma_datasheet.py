"""Sensor sigmas from datasheets (``sigma=manufacturer``; thesis 5.2, Tables 3-5).

A GPS accuracy figure in any measure of thesis Table 3 converted to RMS
(:func:`sigma_from_manufacturer`), per-step sigmas for an IMU from its noise densities
(:func:`imu_sigma_from_datasheet`) and for VO from a drift specification
(:func:`vo_sigma_from_spec`), and all of them for a run (:func:`manufacturer_sigmas`).
Pure numpy: no files, no OpenCV, no Hydra.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from odofuse.core.gnss import convert_accuracy
from odofuse.core.sigma import SensorSigma
from odofuse.errors import ConfigError

__all__ = [
    "sigma_from_manufacturer",
    "imu_sigma_from_datasheet",
    "vo_sigma_from_spec",
    "manufacturer_sigmas",
    "DEFAULT_IMU_ACCEL_NOISE_MPS2_RTHZ",
    "DEFAULT_IMU_GYRO_ARW_RAD_RTS",
    "DEFAULT_VO_DRIFT_PERCENT",
    "DEFAULT_VO_ROT_DRIFT_DEG_PER_M",
]

#: Illustrative accelerometer white noise, 100 ug/sqrt(Hz) (a good automotive MEMS part),
#: in m/s^2/sqrt(Hz). Not the RT3003's datasheet value: replace with yours.
DEFAULT_IMU_ACCEL_NOISE_MPS2_RTHZ = 100e-6 * 9.80665
#: Illustrative gyro angle random walk, 0.2 deg/sqrt(h), in rad/sqrt(s).
DEFAULT_IMU_GYRO_ARW_RAD_RTS = float(np.radians(0.2) / 60.0)
#: Illustrative stereo-VO drift: 1 % of the distance travelled, 0.005 deg/m.
DEFAULT_VO_DRIFT_PERCENT = 1.0
DEFAULT_VO_ROT_DRIFT_DEG_PER_M = 0.005


def sigma_from_manufacturer(
    value_m: float,
    unit: str,
    orientation_rad: float | None = None,
    detail: str = "",
) -> SensorSigma:
    """Per-axis sigma from a datasheet accuracy quoted in any measure of thesis Table 3.

    ``sigma_from_manufacturer(1.5, "CEP").position_m == 1.5 * 0.849``.

    Raises
    ------
    ConfigError : unknown unit (names ``sigma.unit``).
    """
    sigma = convert_accuracy(value_m, unit, "RMS", key="sigma.unit")
    note = f"datasheet {value_m} m {unit.upper()} -> {sigma:.4g} m RMS (Table 3)"
    return SensorSigma(sigma, orientation_rad, "manufacturer", f"{note}; {detail}".rstrip("; "))


def imu_sigma_from_datasheet(
    dt_s: float,
    accel_noise_mps2_rthz: float = DEFAULT_IMU_ACCEL_NOISE_MPS2_RTHZ,
    gyro_arw_rad_rts: float = DEFAULT_IMU_GYRO_ARW_RAD_RTS,
    velocity_sigma_mps: float = 0.0,
) -> SensorSigma:
    """Per-step IMU sigmas from white-noise densities.

    Over one step ``dt`` white accelerometer noise of density ``N_a`` gives a velocity error
    ``N_a sqrt(dt)`` and a position error ``N_a dt^1.5 / sqrt(3)``; a velocity uncertainty
    ``velocity_sigma_mps`` carried into the step adds ``velocity_sigma_mps dt``. White gyro
    noise (angle random walk ``N_g``) gives ``N_g sqrt(dt)`` per axis. The defaults are
    illustrative (see the module constants), not a particular datasheet.
    """
    for key, value in (("dt_s", dt_s), ("accel_noise_mps2_rthz", accel_noise_mps2_rthz),
                       ("gyro_arw_rad_rts", gyro_arw_rad_rts),
                       ("velocity_sigma_mps", velocity_sigma_mps)):
        if not np.isfinite(value) or value < 0 or (key == "dt_s" and value == 0):
            raise ConfigError(f"sigma.imu.{key}: must be finite and >= 0 (dt > 0), got {value}")
    pos = np.hypot(accel_noise_mps2_rthz * dt_s**1.5 / np.sqrt(3.0), velocity_sigma_mps * dt_s)
    rot = gyro_arw_rad_rts * np.sqrt(dt_s)
    detail = (f"IMU datasheet: accel noise {accel_noise_mps2_rthz:.3g} m/s^2/rtHz, gyro ARW "
              f"{gyro_arw_rad_rts:.3g} rad/rts, velocity sigma {velocity_sigma_mps} m/s, "
              f"dt {dt_s} s")
    return SensorSigma(float(pos), float(rot), "manufacturer", detail)


def vo_sigma_from_spec(
    step_m: float,
    drift_percent: float = DEFAULT_VO_DRIFT_PERCENT,
    rot_drift_deg_per_m: float = DEFAULT_VO_ROT_DRIFT_DEG_PER_M,
) -> SensorSigma:
    """Per-step VO sigmas from a KITTI-style drift figure.

    ``position_m = drift_percent / 100 x step_m`` and ``orientation_rad =
    radians(rot_drift_deg_per_m x step_m)``, with ``step_m`` the typical distance per frame
    (e.g. 1 m at 10 m/s and 10 Hz). Defaults are illustrative.
    """
    for key, value in (("step_m", step_m), ("drift_percent", drift_percent),
                       ("rot_drift_deg_per_m", rot_drift_deg_per_m)):
        if not np.isfinite(value) or value < 0:
            raise ConfigError(f"sigma.vo.{key}: must be finite and >= 0, got {value}")
    detail = (f"VO spec: {drift_percent} % and {rot_drift_deg_per_m} deg/m at "
              f"{step_m} m per step")
    return SensorSigma(drift_percent / 100.0 * step_m,
                       float(np.radians(rot_drift_deg_per_m * step_m)), "manufacturer", detail)


def manufacturer_sigmas(sig: Mapping[str, Any], gps_sigma_m: float | None,
                        gps_detail: str = "") -> dict[str, SensorSigma]:
    """Sigmas from datasheet figures (``sigma=manufacturer``): the ``sigma`` settings
    ``{vision,imu}_position_m`` (quoted in ``*_position_unit``) and ``*_orientation_rad``;
    GPS from its own per-axis sigma (m), when there is one."""
    sigmas = {
        "vision": sigma_from_manufacturer(sig["vision_position_m"], sig["vision_position_unit"],
                                          sig["vision_orientation_rad"], "vision datasheet"),
        "imu": sigma_from_manufacturer(sig["imu_position_m"], sig["imu_position_unit"],
                                       sig["imu_orientation_rad"], "imu datasheet"),
    }
    if gps_sigma_m is not None:
        sigmas["gps"] = SensorSigma(float(gps_sigma_m), None, "manufacturer", gps_detail)
    return sigmas


