"""Geodesy on stacked arrays (pure numpy, no I/O): WGS84 <-> ECEF <-> local ENU, and the
KITTI devkit's OXTS-to-pose conversion (spherical Mercator about the first fix).

Angles of latitude/longitude are degrees at the interface (as in OXTS files and
``GpsFixes.lla_deg_deg_m``); roll/pitch/yaw are radians.
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import make_T, rot_from_rpy

__all__ = [
    "WGS84_A_M",
    "WGS84_F",
    "EARTH_RADIUS_MERCATOR_M",
    "lla_to_ecef",
    "ecef_to_lla",
    "lla_to_enu",
    "enu_to_lla",
    "mercator_scale",
    "lla_to_mercator",
    "mercator_to_lla",
    "lla_to_level_m",
    "level_m_to_lla",
    "oxts_to_T_level_imu",
]

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
_E2 = WGS84_F * (2.0 - WGS84_F)
EARTH_RADIUS_MERCATOR_M = 6378137.0  # ``er`` of the KITTI devkit


def _lla(lla_deg_deg_m: np.ndarray) -> np.ndarray:
    return np.atleast_2d(np.asarray(lla_deg_deg_m, dtype=float))


def lla_to_ecef(lla_deg_deg_m: np.ndarray) -> np.ndarray:
    """WGS84 geodetic to Earth-centred Earth-fixed coordinates.

    Parameters
    ----------
    lla_deg_deg_m : (N, 3) latitude (deg), longitude (deg), ellipsoidal altitude (m).

    Returns
    -------
    (N, 3) ECEF x, y, z (m).
    """
    lla = _lla(lla_deg_deg_m)
    lat, lon, alt = np.radians(lla[:, 0]), np.radians(lla[:, 1]), lla[:, 2]
    n = WGS84_A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    x = (n + alt) * np.cos(lat) * np.cos(lon)
    y = (n + alt) * np.cos(lat) * np.sin(lon)
    z = (n * (1.0 - _E2) + alt) * np.sin(lat)
    return np.stack([x, y, z], axis=-1)


def ecef_to_lla(p_ecef_m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`lla_to_ecef` (fixed-point iteration, sub-millimetre near the surface).

    Parameters
    ----------
    p_ecef_m : (N, 3) ECEF (m).

    Returns
    -------
    (N, 3) latitude (deg), longitude (deg), altitude (m).
    """
    p = np.atleast_2d(np.asarray(p_ecef_m, dtype=float))
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    lon = np.arctan2(y, x)
    r_xy = np.hypot(x, y)
    lat = np.arctan2(z, r_xy * (1.0 - _E2))
    for _ in range(6):
        n = WGS84_A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
        alt = r_xy / np.cos(lat) - n
        lat = np.arctan2(z, r_xy * (1.0 - _E2 * n / (n + alt)))
    n = WGS84_A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    alt = r_xy / np.cos(lat) - n
    return np.stack([np.degrees(lat), np.degrees(lon), alt], axis=-1)


def _R_enu_ecef(origin_lla: np.ndarray) -> np.ndarray:
    lat, lon = np.radians(origin_lla[0]), np.radians(origin_lla[1])
    sl, cl, sp, cp = np.sin(lon), np.cos(lon), np.sin(lat), np.cos(lat)
    return np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])


def lla_to_enu(lla_deg_deg_m: np.ndarray, origin_lla_deg_deg_m: np.ndarray) -> np.ndarray:
    """Geodetic points to the local east-north-up frame tangent to WGS84 at ``origin``.

    Parameters
    ----------
    lla_deg_deg_m : (N, 3) latitude, longitude (deg), altitude (m).
    origin_lla_deg_deg_m : (3,) origin of the ENU frame.

    Returns
    -------
    (N, 3) east, north, up (m).
    """
    origin = np.asarray(origin_lla_deg_deg_m, dtype=float).reshape(3)
    d = lla_to_ecef(lla_deg_deg_m) - lla_to_ecef(origin)[0]
    return d @ _R_enu_ecef(origin).T


def enu_to_lla(p_enu_m: np.ndarray, origin_lla_deg_deg_m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`lla_to_enu`: (N, 3) ENU (m) about ``origin`` -> (N, 3) lla."""
    origin = np.asarray(origin_lla_deg_deg_m, dtype=float).reshape(3)
    p = np.atleast_2d(np.asarray(p_enu_m, dtype=float))
    return ecef_to_lla(p @ _R_enu_ecef(origin) + lla_to_ecef(origin)[0])


def mercator_scale(lat0_deg: float) -> float:
    """The devkit's Mercator scale ``s = cos(lat0)`` (``lat0`` = latitude of the first fix)."""
    return float(np.cos(np.radians(lat0_deg)))


def lla_to_mercator(lla_deg_deg_m: np.ndarray, scale: float) -> np.ndarray:
    """KITTI devkit ``latlonToMercator``: (N, 3) lla -> (N, 3) ``(mx, my, alt)`` (m).

    ``mx = s er lon pi/180``, ``my = s er log(tan((90 + lat) pi/360))``, ``er = 6378137``.
    """
    lla = _lla(lla_deg_deg_m)
    er = EARTH_RADIUS_MERCATOR_M
    mx = scale * er * np.radians(lla[:, 1])
    my = scale * er * np.log(np.tan(np.radians(90.0 + lla[:, 0]) / 2.0))
    return np.stack([mx, my, lla[:, 2]], axis=-1)


def mercator_to_lla(mxy_alt_m: np.ndarray, scale: float) -> np.ndarray:
    """Exact inverse of :func:`lla_to_mercator` for the same ``scale``."""
    m = np.atleast_2d(np.asarray(mxy_alt_m, dtype=float))
    er = EARTH_RADIUS_MERCATOR_M
    lon = np.degrees(m[:, 0] / (scale * er))
    lat = np.degrees(2.0 * np.arctan(np.exp(m[:, 1] / (scale * er)))) - 90.0
    return np.stack([lat, lon, m[:, 2]], axis=-1)


def lla_to_level_m(lla_deg_deg_m: np.ndarray, origin_lla_deg_deg_m: np.ndarray) -> np.ndarray:
    """Geodetic points to the devkit's local level frame about ``origin`` (east, north, up).

    Mercator with ``s = cos(lat of origin)``, minus the origin: the translation part of
    :func:`oxts_to_T_level_imu` when ``origin`` is the first record.

    Parameters
    ----------
    lla_deg_deg_m : (N, 3) latitude, longitude (deg), altitude (m).
    origin_lla_deg_deg_m : (3,) origin.

    Returns
    -------
    (N, 3) east, north, up (m).
    """
    origin = np.asarray(origin_lla_deg_deg_m, dtype=float).reshape(1, 3)
    s = mercator_scale(origin[0, 0])
    return lla_to_mercator(lla_deg_deg_m, s) - lla_to_mercator(origin, s)


def level_m_to_lla(p_level_m: np.ndarray, origin_lla_deg_deg_m: np.ndarray) -> np.ndarray:
    """Exact inverse of :func:`lla_to_level_m`: (N, 3) level-frame metres -> (N, 3) lla."""
    origin = np.asarray(origin_lla_deg_deg_m, dtype=float).reshape(1, 3)
    s = mercator_scale(origin[0, 0])
    return mercator_to_lla(np.atleast_2d(p_level_m) + lla_to_mercator(origin, s), s)


def oxts_to_T_level_imu(lla_deg_deg_m: np.ndarray, rpy_rad: np.ndarray) -> np.ndarray:
    """OXTS records to poses of the IMU in the local level frame (KITTI devkit / pykitti).

    Translation: Mercator ``(mx, my, alt)`` with ``s = cos(lat of record 0)``, minus that of
    record 0, so axes are east, north, up (m) and record 0 sits at the origin. Rotation:
    ``Rz(yaw) Ry(pitch) Rx(roll)``, absolute, i.e. the attitude of the IMU in the level frame
    (not re-based on the first record, unlike the devkit's ``convertOxtsToPose``).

    Parameters
    ----------
    lla_deg_deg_m : (N, 3) latitude, longitude (deg), altitude (m).
    rpy_rad : (N, 3) roll, pitch, yaw (rad).

    Returns
    -------
    (N, 4, 4) ``T_level_imu``.
    """
    lla = _lla(lla_deg_deg_m)
    rpy = np.atleast_2d(np.asarray(rpy_rad, dtype=float))
    R = rot_from_rpy(rpy[:, 0], rpy[:, 1], rpy[:, 2])
    return make_T(R, lla_to_level_m(lla, lla[0]))
