"""The joint filter's IMU bias fault test (``fusion.joint.bias_fault.*``) on a synthetic circle."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.types import ImuSamples
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.joint import BiasFault
from tests.fusion import synth

IMU_GPS = frozenset({"imu", "gps"})


def _rmse_2d(res, drive) -> float:
    e = res.trajectory.p_world_m[:, :2] - drive.truth.p_world_m[:, :2]
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


def _with_bias_step(inputs, t_step_s: float = 10.0):
    imu = inputs.imu
    on = (imu.t_s >= t_step_s)[:, None]
    faulty = ImuSamples(imu.t_s, imu.accel_mps2 + on * np.array([0.2, -0.1, 0.0]),
                        imu.gyro_radps + on * np.array([0.0, 0.0, 0.005]))
    return dataclasses.replace(inputs, imu=faulty)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bias_step_is_detected_and_re_estimated(seed: int) -> None:
    drive = synth.circle_drive(n=600)
    clean = synth.inputs(drive, np.random.default_rng(seed), vo=False)
    faulty = _with_bias_step(clean)
    res_clean = run_joint(clean, JointParams(), IMU_GPS)
    res = run_joint(faulty, JointParams(), IMU_GPS)
    off = run_joint(faulty, JointParams(bias_fault=BiasFault(window=0)), IMU_GPS)
    assert res_clean.info["n_bias_reopened"] == 0  # no false alarm on the clean drive
    assert res.info["n_bias_reopened"] >= 1
    # (a horizontal accelerometer bias trades off against roll/pitch on a level circle, so
    # only the gyro bias is checked; drive 0020's test checks both)
    # off by 1.5e-4 / 3.2e-4 / 4.7e-4 rad/s (seeds 0, 1, 2)
    np.testing.assert_allclose(res.info["gyro_bias_radps"][-1, 2], 0.005, atol=0.00059)
    # measured (seeds 0, 1, 2; pos_rw_m_per_sqrt_s 0.09): clean 0.307 / 0.142 / 0.187 m,
    # with the fault 0.417 / 0.233 / 0.352 m, without the fault test 2.09 / 1.74 / 1.48 m
    # (ratio 0.20 / 0.13 / 0.24)
    assert _rmse_2d(res, drive) <= 0.52
    assert _rmse_2d(res, drive) < 0.3 * _rmse_2d(off, drive)


def test_bias_fault_params_are_checked() -> None:
    from odofuse.errors import ConfigError

    with pytest.raises(ConfigError, match=r"fusion.joint.bias_fault.prob: must be in \(0, 1\)"):
        JointParams(bias_fault=BiasFault(prob=1.0))
    with pytest.raises(ConfigError, match="fusion.joint.bias_fault.window: must be >= 0"):
        JointParams(bias_fault=BiasFault(window=-1))
