"""A run's output frame back on the Earth: geo_reference and world_to_lla."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.frames import (
    T_cam0first_level,
    geo_reference,
    level_to_cam0_first,
    to_output_frame,
    world_to_lla,
)
from odofuse.core.geodesy import lla_to_level_m
from odofuse.core.geometry import make_T, so3_exp
from odofuse.core.types import GpsFixes, Trajectory
from odofuse.errors import FusionError


def _fixes(n: int = 50, seed: int = 0) -> GpsFixes:
    rng = np.random.default_rng(seed)
    lla = np.column_stack([49.0 + np.cumsum(rng.uniform(0, 2e-5, n)),
                           8.4 + np.cumsum(rng.uniform(0, 3e-5, n)),
                           110.0 + rng.normal(0, 0.5, n)])
    return GpsFixes(np.arange(n) * 0.1, lla, lla_to_level_m(lla, lla[0]))


def test_level_frame_maps_fixes_back_to_their_lla() -> None:
    gps = _fixes()
    geo = geo_reference("level", None, gps)
    assert geo is not None
    np.testing.assert_array_equal(geo.T_level_world, np.eye(4))
    lla = world_to_lla(gps.p_enu_m, geo)
    np.testing.assert_allclose(lla[:, :2], gps.lla_deg_deg_m[:, :2], rtol=0, atol=1e-11)
    np.testing.assert_allclose(lla[:, 2], gps.lla_deg_deg_m[:, 2], rtol=0, atol=1e-8)


def test_cam0_first_frame_goes_through_the_registration() -> None:
    gps = _fixes(seed=1)
    n = len(gps)
    R = so3_exp(np.column_stack([np.zeros(n), np.zeros(n), np.linspace(0.3, 0.9, n)]))
    imu = Trajectory(gps.t_s, make_T(R, gps.p_enu_m), "level", "imu")
    T_cam0_imu = make_T(so3_exp(np.array([1.2, -1.2, 1.2])), np.array([0.3, -0.8, 1.1]))
    T_c0f_level = T_cam0first_level(imu.T_world_body[0], T_cam0_imu)
    cam0 = level_to_cam0_first(imu, T_cam0_imu, T_c0f_level)
    geo = geo_reference("cam0_first", T_c0f_level, gps)
    assert geo is not None
    # cam0 sits 1.4 m from the IMU: on the map, that far from the fixes
    d_m = np.linalg.norm(lla_to_level_m(world_to_lla(cam0.p_world_m, geo),
                                        gps.lla_deg_deg_m[0]) - gps.p_enu_m, axis=1)
    np.testing.assert_allclose(d_m, np.linalg.norm([0.3, -0.8, 1.1]), atol=1e-6)
    # the IMU's own position in cam0_first lands on its fixes
    T_imu = to_output_frame(imu, "cam0_first", T_cam0_imu, T_c0f_level, True).T_world_body \
        @ T_cam0_imu
    np.testing.assert_allclose(world_to_lla(T_imu[:, :3, 3], geo)[:, :2],
                               gps.lla_deg_deg_m[:, :2], rtol=0, atol=1e-11)


def test_no_geo_reference_without_gps_or_registration() -> None:
    gps = _fixes()
    assert geo_reference("level", None, None) is None
    assert geo_reference("cam0_first", None, gps) is None
    shifted = GpsFixes(gps.t_s, gps.lla_deg_deg_m, gps.p_enu_m + 1.0)
    with pytest.raises(FusionError, match="first fix is not the level origin"):
        geo_reference("level", None, shifted)


def test_to_output_frame_needs_the_extrinsics() -> None:
    gps = _fixes()
    imu = Trajectory(gps.t_s, make_T(np.eye(3)[None].repeat(len(gps), 0), gps.p_enu_m),
                     "level", "imu")
    with pytest.raises(FusionError, match="T_cam0_imu"):
        to_output_frame(imu, "cam0_first", None, None, False)
