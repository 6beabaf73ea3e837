"""The synthetic highway (``dataset.synthetic.route.road=highway``, ``dataset=synthetic_highway``):
driven at speed from the first frame, gentle curves, a wide road whose texture is mostly far."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.errors import ConfigError
from odofuse.pipeline.presets import synthetic_preset
from odofuse.sim.drive import synthetic_scene
from odofuse.sim.params import SyntheticParams
from odofuse.sim.route import simulate_motion
from odofuse.sim.scene import build_world


def _preset() -> SyntheticParams:
    return synthetic_preset("synthetic_highway")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_highway_preset_cruises_through_gentle_curves(seed: int) -> None:
    """``dataset=synthetic_highway``: 27 m/s (2.7 m a frame) from the first frame to the last,
    >= 800 m, curves whose lateral acceleration stays below 1.5 m/s^2, grades <= 3 %."""
    params = _preset()
    assert params.route.road == "highway"
    m = simulate_motion(params, np.random.default_rng(seed))
    speed = np.hypot(m.v_level_mps[:, 0], m.v_level_mps[:, 1])
    np.testing.assert_allclose(speed, 27.0, atol=1e-9)
    step_m = np.linalg.norm(np.diff(m.T_level_imu[:, :3, 3], axis=0), axis=1)
    assert step_m.min() > 2.69 and step_m.sum() > 800.0
    yaw_change = np.degrees(np.ptp(np.unwrap(m.rpy_rad[:, 2])))
    assert 5.0 < yaw_change < 35.0, yaw_change  # two curves of 6-17 deg
    lat = np.abs(speed * m.omega_imu_radps[:, 2])
    assert lat.max() < 1.5 + 0.05, lat.max()
    grade = m.v_level_mps[:, 2] / speed
    assert 0.015 < np.abs(grade).max() <= 0.03 + 1e-9


def test_highway_boxes_stand_off_the_road_and_most_are_far() -> None:
    """No box within 12 m of the path; the houses beside it are 25 m off or more, and a
    street's buildings and parked cars are not there."""
    params = _preset().with_parts(route={"n_frames": 120})
    m = simulate_motion(params, np.random.default_rng(3))
    world = build_world(m.path_xy_m, -params.imu.height_m, np.random.default_rng(4), 64,
                        road="highway")
    street = build_world(m.path_xy_m, -params.imu.height_m, np.random.default_rng(4), 64)
    d = np.linalg.norm(world.center_xy_m[:, None, :] - m.path_xy_m[None], axis=2).min(axis=1)
    near_face = d - np.abs(world.half_xy_m[:, 1])
    assert near_face.min() > 12.0 - 0.5, near_face.min()
    big = world.height_m > 4.0  # houses and far blocks (rails 0.8 m, lamps are thin)
    thin = np.min(world.half_xy_m, axis=1) < 0.2
    assert np.all(d[big & ~thin] > 25.0)
    assert len(world.height_m) < len(street.height_m)
    d_street = np.linalg.norm(street.center_xy_m[:, None, :] - m.path_xy_m[None],
                              axis=2).min(axis=1)
    assert np.median(d[~thin]) > 2 * np.median(d_street)


def test_highway_scene_renders_from_the_preset() -> None:
    """The drive's scene is built with the highway's world (``route.road`` reaches it)."""
    params = _preset().with_parts(route={"n_frames": 20}, camera={"texture_size_px": 64})
    scene = synthetic_scene(params, np.random.default_rng(0))
    assert scene.world is not None
    rails = (scene.world.height_m < 1.0) & (np.max(scene.world.half_xy_m, axis=1) > 5.0)
    assert rails.any()  # guard rails: long, low boxes a street has none of


@pytest.mark.parametrize("route", [{"legs": 2}, {"rest_start_s": 3.0}])
def test_highway_needs_one_leg_and_no_standstill(route: dict) -> None:
    with pytest.raises(ConfigError, match=r"dataset\.synthetic\.route\.road=highway"):
        SyntheticParams().with_parts(route={"road": "highway", "rest_start_s": 0.0, **route})


def test_unknown_road_names_the_key() -> None:
    with pytest.raises(ConfigError, match=r"dataset\.synthetic\.route\.road: must be one of"):
        SyntheticParams().with_parts(route={"road": "autobahn"})
