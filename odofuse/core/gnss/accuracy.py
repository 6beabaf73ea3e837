"""GPS accuracy figures (thesis ch. 5): service accuracies, accuracy-measure conversion and
the azimuth rotation of ENU coordinates into a local frame.

* :data:`SERVICE_ACCURACY_M` is thesis Table 2 (metres).
* :data:`CONVERSION` is thesis Table 3: ``CONVERSION[given][wanted]`` is the factor that turns
  an accuracy figure quoted in the measure ``given`` into the measure ``wanted``
  (``RMS = 0.409 x R95``). "RMS" is read as the one-dimensional RMS, i.e. the per-axis
  standard deviation of a zero-mean error (the horizontal measures CEP, DRMS, R95, 2DRMS
  and R99.7 are then the usual circular-normal multiples of it: CEP = 1.18 sigma,
  DRMS = sqrt(2) sigma, ...).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from odofuse.errors import ConfigError

__all__ = [
    "SERVICE_ACCURACY_M",
    "ACCURACY_UNITS",
    "CONVERSION",
    "convert_accuracy",
    "sigma_per_axis_m",
    "enu_to_local",
    "local_to_enu",
]

#: Thesis Table 2: accuracy of each GPS service (m), quoted in the unit ``GpsParams.accuracy_unit``.
SERVICE_ACCURACY_M: Mapping[str, float] = MappingProxyType(
    {"SPS": 1.5, "SBAS": 0.6, "DGPS": 0.4, "PPP": 0.1, "RTK": 0.01}
)

#: Accuracy measures of thesis Table 3, in its row/column order.
ACCURACY_UNITS: tuple[str, ...] = ("RMS", "CEP", "DRMS", "R95", "2DRMS", "R99.7")

_TABLE3 = np.array(
    [
        [1.0, 1.18, 1.41, 2.45, 2.83, 3.41],
        [0.849, 1.0, 1.2, 2.08, 2.4, 2.9],
        [0.707, 0.833, 1.0, 1.73, 2.0, 2.41],
        [0.409, 0.481, 0.578, 1.0, 1.16, 1.39],
        [0.354, 0.416, 0.5, 0.865, 1.0, 1.21],
        [0.293, 0.345, 0.415, 0.718, 0.830, 1.0],
    ]
)
_TABLE3.setflags(write=False)

#: Thesis Table 3 as a nested mapping: ``CONVERSION[given][wanted]`` (rows given, columns wanted).
CONVERSION: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        row: MappingProxyType({col: float(_TABLE3[i, j]) for j, col in enumerate(ACCURACY_UNITS)})
        for i, row in enumerate(ACCURACY_UNITS)
    }
)


def _unit(name: str, key: str) -> str:
    """Canonical (upper-case) accuracy measure, or ConfigError naming ``key``."""
    canon = str(name).strip().upper()
    if canon not in ACCURACY_UNITS:
        raise ConfigError(
            f"{key}: unknown accuracy unit {name!r}; allowed: {', '.join(ACCURACY_UNITS)}"
        )
    return canon


def convert_accuracy(
    value_m: float, from_unit: str, to_unit: str, key: str = "gps.accuracy_unit"
) -> float:
    """Convert an accuracy figure between measures with thesis Table 3.

    Parameters
    ----------
    value_m : accuracy (m) quoted in ``from_unit``.
    from_unit, to_unit : one of :data:`ACCURACY_UNITS` (case-insensitive).
    key : configuration key named in the error message.

    Returns
    -------
    The same accuracy expressed in ``to_unit`` (m), e.g. ``convert_accuracy(1.5, "CEP",
    "RMS") = 1.2735``.

    Raises
    ------
    ConfigError : unknown unit (the message names ``key`` and the allowed values).
    """
    src, dst = _unit(from_unit, key), _unit(to_unit, key)
    return float(value_m) * CONVERSION[src][dst]


def sigma_per_axis_m(service: str, accuracy_unit: str, sigma_m: float | None = None) -> float:
    """Per-axis standard deviation (m) of a GPS service class.

    Parameters
    ----------
    service : key of :data:`SERVICE_ACCURACY_M` (case-insensitive), config key ``gps.service``.
    accuracy_unit : the measure in which the service figure is quoted (config key
        ``gps.accuracy_unit``); it is converted to RMS, the per-axis sigma.
    sigma_m : explicit per-axis sigma (m); overrides the service figure when given (the
        service and unit are still validated).

    Raises
    ------
    ConfigError : unknown service or unit, or a non-positive ``sigma_m``.
    """
    svc = str(service).strip().upper()
    if svc not in SERVICE_ACCURACY_M:
        raise ConfigError(
            f"gps.service: unknown GPS service {service!r}; allowed: "
            f"{', '.join(SERVICE_ACCURACY_M)}"
        )
    unit = _unit(accuracy_unit, "gps.accuracy_unit")
    if sigma_m is not None:
        if not np.isfinite(sigma_m) or sigma_m < 0:
            raise ConfigError(f"gps.sigma_m: must be a finite value >= 0, got {sigma_m!r}")
        return float(sigma_m)
    return convert_accuracy(SERVICE_ACCURACY_M[svc], unit, "RMS")


def _rotation_about_up(azimuth_rad: float) -> np.ndarray:
    c, s = np.cos(azimuth_rad), np.sin(azimuth_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def enu_to_local(p_enu_m: np.ndarray, azimuth_rad: float) -> np.ndarray:
    """Thesis ch. 5 rotation of ENU coordinates into the local frame of azimuth ``theta``.

    ``L = E cos(theta) - N sin(theta)``, ``M = E sin(theta) + N cos(theta)``, Up unchanged.

    Parameters
    ----------
    p_enu_m : (N, 3) or (3,) east, north, up (m).
    azimuth_rad : azimuth angle theta of the local frame (rad).

    Returns
    -------
    Same shape: local L, M, Up (m).
    """
    p = np.asarray(p_enu_m, dtype=float)
    return p @ _rotation_about_up(azimuth_rad).T


def local_to_enu(p_local_m: np.ndarray, azimuth_rad: float) -> np.ndarray:
    """Inverse of :func:`enu_to_local`: (N, 3) or (3,) L, M, Up (m) -> east, north, up (m)."""
    p = np.asarray(p_local_m, dtype=float)
    return p @ _rotation_about_up(azimuth_rad)
