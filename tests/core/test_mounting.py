"""The IMU's mounting in the car: given, turned into the car frame, estimated in motion."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import rot_from_rpy
from odofuse.core.gnss import GpsParams, simulate_gps
from odofuse.core.imu import ImuParams, imu_mounting
from odofuse.core.mounting import Mounting, given_mounting, to_car_frame
from odofuse.core.types import GpsFixes, ImuSamples
from odofuse.errors import ConfigError, MissingDataError
from odofuse.sim.drive import synthetic_scene
from odofuse.sim.params import CameraRig, ImuSim, Route, SyntheticParams
from odofuse.sim.route import simulate_motion
from odofuse.sim.sensors import imu_readings

MOUNT_DEG = (0.0, 2.0, 3.0)  # roll, pitch, yaw of the IMU in the car


def _drive(seed: int, mount_deg: tuple[float, float, float], service: str = "DGPS",
           imu: str = "tactical_mems") -> tuple[ImuSamples, GpsFixes]:
    """The default 30 s synthetic drive (no images) with its IMU turned by ``mount_deg``,
    and its fixes degraded to ``service``."""
    params = SyntheticParams(camera=CameraRig(render_images=False),
                             imu=ImuSim(grade=imu, mount_rpy_deg=mount_deg))
    scene = synthetic_scene(params, np.random.default_rng(seed))
    t = scene.motion.t_s
    p = scene.motion.T_level_imu[:, :3, 3]
    fixes = simulate_gps(GpsFixes(t, np.zeros_like(p), p), GpsParams(service=service),
                         np.random.default_rng([seed, 11]))
    return ImuSamples(t, scene.accel_mps2, scene.gyro_radps), fixes


def test_given_mounting_turns_samples_into_the_car_frame() -> None:
    """Samples in the IMU's axes come back to the car's; the zero mount is the same object."""
    rng = np.random.default_rng(0)
    t = np.arange(5) * 0.1
    f_car, w_car = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    R = rot_from_rpy(*np.radians([1.0, 2.0, 3.0]))[0]
    imu = ImuSamples(t, f_car @ R, w_car @ R)  # R^T x: the readings of the turned IMU
    car = to_car_frame(imu, given_mounting((1.0, 2.0, 3.0)))
    np.testing.assert_allclose(car.accel_mps2, f_car, atol=1e-12)
    np.testing.assert_allclose(car.gyro_radps, w_car, atol=1e-12)
    assert to_car_frame(imu, given_mounting((0.0, 0.0, 0.0))) is imu
    record = given_mounting((1.0, 2.0, 3.0)).record()
    assert record["method"] == "given"
    assert record["pitch_deg"] == pytest.approx(2.0) and record["yaw_deg"] == pytest.approx(3.0)


def test_bad_mounting_settings_fail_with_the_key() -> None:
    """Unknown method, wrong shape, non-finite angles: a ConfigError naming the key."""
    with pytest.raises(ConfigError, match="imu.mounting"):
        ImuParams(mounting="guess")
    with pytest.raises(ConfigError, match="imu.mount_rpy_deg"):
        ImuParams(mount_rpy_deg=(1.0, 2.0))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="imu.mount_window_s"):
        ImuParams(mount_window_s=0.0)
    with pytest.raises(ConfigError, match=r"dataset\.synthetic\.imu\.mount_rpy_deg"):
        ImuSim(mount_rpy_deg=(0.0, float("nan"), 0.0))
    with pytest.raises(ConfigError):
        Mounting(np.array([0.0, np.inf, 0.0]))


def test_synthetic_mounting_turns_the_readings_only() -> None:
    """Error-free readings of a mounted IMU are ``R_car_imu^T`` times the car's."""
    quiet = SyntheticParams(camera=CameraRig(render_images=False), route=Route(n_frames=40),
                            imu=ImuSim(accel_bias_mps2=0.0, accel_noise_std_mps2=0.0,
                                       gyro_bias_radps=0.0, gyro_noise_std_radps=0.0))
    motion = simulate_motion(quiet, np.random.default_rng(3))
    f0, w0 = imu_readings(motion, quiet, np.random.default_rng(4))
    mounted = quiet.with_parts(imu={"mount_rpy_deg": MOUNT_DEG})
    f1, w1 = imu_readings(motion, mounted, np.random.default_rng(4))
    R = rot_from_rpy(*np.radians(MOUNT_DEG))[0]
    np.testing.assert_allclose(f1, f0 @ R, atol=1e-12)
    np.testing.assert_allclose(w1, w0 @ R, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_estimate_recovers_pitch_and_yaw_of_the_mounting(seed: int) -> None:
    """A tactical-grade IMU turned 2 deg in pitch and 3 deg in yaw, DGPS fixes, the 30 s
    drive: both angles are recovered to 0.3 deg (measured at most 0.20 / 0.24 deg over
    these seeds)."""
    imu, fixes = _drive(seed, MOUNT_DEG)
    mounting = imu_mounting(imu, ImuParams(mounting="estimate"), fixes)
    err_deg = np.degrees(mounting.rpy_rad) - np.array(MOUNT_DEG)
    assert mounting.method == "estimate" and "in-motion alignment" in mounting.detail
    assert abs(err_deg[1]) < 0.3 and abs(err_deg[2]) < 0.3, err_deg


def test_estimate_of_an_unturned_imu_stays_near_zero() -> None:
    """No mounting: the estimate is within the same 0.3 deg of zero."""
    imu, fixes = _drive(0, (0.0, 0.0, 0.0))
    mounting = imu_mounting(imu, ImuParams(mounting="estimate"), fixes)
    assert np.all(np.abs(np.degrees(mounting.rpy_rad)) < 0.3), np.degrees(mounting.rpy_rad)


def test_estimate_needs_fixes_and_motion() -> None:
    """Without GPS, or with a car that never moves, the estimate says why."""
    imu, fixes = _drive(0, MOUNT_DEG)
    with pytest.raises(MissingDataError, match="needs GPS fixes"):
        imu_mounting(imu, ImuParams(mounting="estimate"), None)
    n = 60
    still = ImuSamples(imu.t_s[:n], imu.accel_mps2[:1].repeat(n, 0),
                       np.zeros((n, 3)))
    parked = GpsFixes(fixes.t_s[:n], np.zeros((n, 3)), np.zeros((n, 3)))
    with pytest.raises(MissingDataError, match="never moves"):
        imu_mounting(still, ImuParams(mounting="estimate"), parked)
