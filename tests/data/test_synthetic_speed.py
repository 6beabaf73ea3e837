"""The synthetic drive's wheel-speed sensor: its errors, its own random stream, its file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.data.loaders import load_synthetic
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io.speed_files import SPEED_FILE, read_speed, write_speed
from odofuse.sim.drive import synthetic_scene
from odofuse.sim.params import CameraRig, SyntheticParams
from odofuse.sim.route import simulate_motion
from odofuse.sim.sensors import imu_readings, wheel_speed

NO_IMAGES = SyntheticParams(camera=CameraRig(render_images=False))


def _true_forward_speed(scene) -> np.ndarray:  # noqa: ANN001 - SyntheticScene
    R = scene.motion.T_level_imu[:, :3, :3]
    return np.einsum("nj,nj->n", R[:, :, 0], scene.motion.v_level_mps)


def test_wheel_speed_has_the_configured_scale_error_and_noise() -> None:
    p = NO_IMAGES.with_parts(speed={"scale_error": 0.03, "noise_std_mps": 0.05})
    scene = synthetic_scene(p, np.random.default_rng(4))
    v = _true_forward_speed(scene)
    moving = v > 1.0
    assert moving.sum() > 100
    err = scene.speed_mps[moving] - 1.03 * v[moving]
    assert abs(err.mean()) < 0.015  # 3 sigma of the mean of > 100 samples
    assert np.std(err) == pytest.approx(0.05, rel=0.15)
    assert np.all(scene.speed_mps[np.abs(v) < 1e-6] == 0.0)  # at rest the wheels read 0
    # the forward axis carries the whole velocity on flat ground: speed = |v| there
    np.testing.assert_allclose(np.abs(v), np.linalg.norm(scene.motion.v_level_mps, axis=1),
                               atol=0.05)


def test_wheel_speed_leaves_every_other_draw_as_it_was() -> None:
    """The speed noise has a stream of its own: the motion and the IMU errors are those of
    the four streams the scene drew before the wheel speed existed."""
    rng = np.random.default_rng(5)
    scene = synthetic_scene(NO_IMAGES, rng)
    r_motion, r_imu = np.random.default_rng(5).spawn(4)[:2]
    motion = simulate_motion(NO_IMAGES, r_motion)
    accel, gyro = imu_readings(motion, NO_IMAGES, r_imu)
    np.testing.assert_array_equal(scene.motion.T_level_imu, motion.T_level_imu)
    np.testing.assert_array_equal(scene.accel_mps2, accel)
    np.testing.assert_array_equal(scene.gyro_radps, gyro)
    other = wheel_speed(motion, NO_IMAGES, np.random.default_rng(5).spawn(5)[4])
    np.testing.assert_array_equal(scene.speed_mps, other)


def test_the_loader_reads_the_speed_on_the_frame_clock(tmp_path: Path) -> None:
    p = NO_IMAGES.with_parts(route={"n_frames": 60, "rest_start_s": 1.0})
    seq = load_synthetic(tmp_path, p, seed=3)
    scene = synthetic_scene(p, np.random.default_rng(3))
    assert seq.speed is not None and len(seq.speed) == len(seq)
    np.testing.assert_allclose(seq.speed.t_s, seq.t_s, atol=1e-9)
    np.testing.assert_allclose(seq.speed.speed_mps, scene.speed_mps, atol=1e-6)
    part = load_synthetic(tmp_path, p, seed=3, first=10, last=29, step=2)
    assert part.speed is not None
    np.testing.assert_allclose(part.speed.t_s[0], 0.0, atol=1e-9)  # frame 10's time origin
    np.testing.assert_allclose(part.speed.speed_mps[0], scene.speed_mps[10], atol=1e-6)
    assert part.speed.t_s[-1] <= part.t_s[-1] + 0.05


def test_speed_file_round_trip_and_bad_records(tmp_path: Path) -> None:
    path = tmp_path / SPEED_FILE
    write_speed(path, np.array([10, 20, 30]), np.array([0.0, 1.5, -2.25]))
    t, v = read_speed(path)
    np.testing.assert_array_equal(t, [10, 20, 30])
    np.testing.assert_allclose(v, [0.0, 1.5, -2.25])
    for text, what in (("10 1.0\n5 2.0\n", "not after"), ("10 nan\n", "non-finite"),
                       ("10\n", "expected"), ("10 fast\n", "bad speed record"), ("", "no speed")):
        path.write_text(text)
        with pytest.raises(DataFormatError, match=what):
            read_speed(path)


@pytest.mark.parametrize(("field", "value"), [("scale_error", 0.7), ("scale_error", -0.5),
                                              ("noise_std_mps", -0.1),
                                              ("noise_std_mps", float("nan"))])
def test_bad_speed_settings_name_the_key(field: str, value: float) -> None:
    """An out-of-range wheel-speed setting raises ConfigError naming its full key."""
    with pytest.raises(ConfigError, match=rf"dataset\.synthetic\.speed\.{field}: must be"):
        NO_IMAGES.with_parts(speed={field: value})
