"""The synthetic IMU's rate convention (``dataset.synthetic.imu.rates``): instantaneous rates,
or the interval means KITTI's synced OXTS records carry."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import angle_between_rotations, so3_exp
from odofuse.errors import ConfigError
from odofuse.sim.params import CameraRig, SyntheticParams
from odofuse.sim.route import simulate_motion
from odofuse.sim.sensors import imu_readings

EXACT = SyntheticParams(camera=CameraRig(render_images=False)).with_parts(
    imu={"accel_noise_std_mps2": 0.0, "accel_bias_mps2": 0.0, "gyro_noise_std_radps": 0.0,
         "gyro_bias_radps": 0.0})


def _end_sample_attitudes(R0: np.ndarray, gyro: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    R = [R0]
    for k in range(1, len(t_s)):
        R.append(R[-1] @ so3_exp(gyro[k] * (t_s[k] - t_s[k - 1])))
    return np.stack(R)


def test_interval_mean_rates_integrate_to_the_attitudes_with_the_end_sample() -> None:
    """Exact readings: the interval means, each applied over the interval before its record,
    give every attitude back; the instantaneous rates so applied do not (the drive turns)."""
    motion = simulate_motion(EXACT, np.random.default_rng(0))
    R_true = motion.T_level_imu[:, :3, :3]
    _, mean = imu_readings(motion, EXACT.with_parts(imu={"rates": "interval_mean"}),
                           np.random.default_rng(1))
    _, inst = imu_readings(motion, EXACT, np.random.default_rng(1))
    np.testing.assert_array_equal(mean[0], inst[0])
    err_mean = angle_between_rotations(_end_sample_attitudes(R_true[0], mean, motion.t_s),
                                       R_true)
    err_inst = angle_between_rotations(_end_sample_attitudes(R_true[0], inst, motion.t_s),
                                       R_true)
    assert err_mean.max() < 1e-6  # rad: arccos's resolution near zero
    assert err_inst.max() > 1e-3  # rad: the instantaneous rate's end sample over turns


def test_rates_setting_is_checked() -> None:
    with pytest.raises(ConfigError, match="rates"):
        EXACT.with_parts(imu={"rates": "mean"})
