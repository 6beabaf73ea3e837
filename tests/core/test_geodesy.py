"""WGS84 / ENU / devkit-Mercator conversions: seeded round trips and known values."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core import geodesy as gd
from odofuse.core.geometry import rot_from_rpy


def _random_lla(rng: np.random.Generator, n: int = 200) -> np.ndarray:
    return np.column_stack([rng.uniform(-80, 80, n), rng.uniform(-180, 180, n),
                            rng.uniform(-100, 3000, n)])


def test_ecef_round_trip() -> None:
    lla = _random_lla(np.random.default_rng(0))
    back = gd.ecef_to_lla(gd.lla_to_ecef(lla))
    np.testing.assert_allclose(back[:, :2], lla[:, :2], atol=1e-10)
    np.testing.assert_allclose(back[:, 2], lla[:, 2], atol=1e-4)


def test_ecef_known_values() -> None:
    np.testing.assert_allclose(gd.lla_to_ecef([[0.0, 0.0, 0.0]]), [[gd.WGS84_A_M, 0, 0]])
    b = gd.WGS84_A_M * (1 - gd.WGS84_F)
    np.testing.assert_allclose(gd.lla_to_ecef([[90.0, 0.0, 0.0]]), [[0, 0, b]], atol=1e-6)


def test_enu_round_trip_and_origin() -> None:
    rng = np.random.default_rng(1)
    origin = np.array([49.0, 8.4, 110.0])
    enu = rng.uniform(-2000, 2000, (100, 3))
    lla = gd.enu_to_lla(enu, origin)
    np.testing.assert_allclose(gd.lla_to_enu(lla, origin), enu, atol=1e-6)
    np.testing.assert_allclose(gd.lla_to_enu(origin[None], origin), 0.0, atol=1e-9)


def test_enu_axes() -> None:
    origin = np.array([49.0, 8.4, 110.0])
    east = gd.lla_to_enu([[49.0, 8.401, 110.0]], origin)[0]
    north = gd.lla_to_enu([[49.001, 8.4, 110.0]], origin)[0]
    up = gd.lla_to_enu([[49.0, 8.4, 120.0]], origin)[0]
    assert east[0] > 70 and abs(east[1]) < 0.01
    assert north[1] > 110 and abs(north[0]) < 1e-6
    np.testing.assert_allclose(up, [0, 0, 10], atol=1e-6)


def test_mercator_inverse() -> None:
    lla = _random_lla(np.random.default_rng(2))
    s = gd.mercator_scale(lla[0, 0])
    np.testing.assert_allclose(gd.mercator_to_lla(gd.lla_to_mercator(lla, s), s), lla,
                               atol=1e-9)


def test_mercator_devkit_formula() -> None:
    lat, lon, lat0 = 49.01, 8.43, 49.0
    s = np.cos(lat0 * np.pi / 180)
    mx = s * 6378137 * lon * np.pi / 180
    my = s * 6378137 * np.log(np.tan((90 + lat) * np.pi / 360))
    m = gd.lla_to_mercator([[lat, lon, 5.0]], gd.mercator_scale(lat0))[0]
    np.testing.assert_allclose(m, [mx, my, 5.0], rtol=1e-14)


def test_level_frame_round_trip_and_scale() -> None:
    rng = np.random.default_rng(3)
    origin = np.array([49.0, 8.4, 110.0])
    p = rng.uniform(-500, 500, (50, 3))
    lla = gd.level_m_to_lla(p, origin)
    np.testing.assert_allclose(gd.lla_to_level_m(lla, origin), p, atol=1e-7)
    # the devkit's sphere differs from WGS84 by a fraction of a percent in scale
    enu = gd.lla_to_enu(lla, origin)
    ratio = np.linalg.norm(enu[:, :2], axis=1) / np.linalg.norm(p[:, :2], axis=1)
    assert np.all(np.abs(ratio - 1) < 5e-3)


def test_oxts_to_T_level_imu() -> None:
    rng = np.random.default_rng(4)
    origin = np.array([48.98, 8.39, 115.0])
    p = np.cumsum(rng.normal(0, 1, (20, 3)), axis=0)
    p -= p[0]
    rpy = rng.uniform(-0.3, 0.3, (20, 3))
    T = gd.oxts_to_T_level_imu(gd.level_m_to_lla(p, origin), rpy)
    assert T.shape == (20, 4, 4)
    np.testing.assert_allclose(T[:, :3, 3], p, atol=1e-7)
    np.testing.assert_allclose(T[:, :3, :3], rot_from_rpy(rpy[:, 0], rpy[:, 1], rpy[:, 2]))
    np.testing.assert_allclose(T[:, 3], np.tile([0, 0, 0, 1.0], (20, 1)))


@pytest.mark.parametrize("lat0", [0.0, 49.0, -33.0])
def test_mercator_scale(lat0: float) -> None:
    assert gd.mercator_scale(lat0) == pytest.approx(np.cos(np.radians(lat0)))
