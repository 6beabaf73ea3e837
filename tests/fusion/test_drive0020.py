"""Accuracy on real KITTI data: raw 2011_09_30_drive_0020 (1104 frames, 1.2 km), IMU + GPS.

GPS: the RTK-grade OXTS fixes degraded with 1.5 m per horizontal axis (GpsParams, seed 0).
Ground truth: the OXTS pose ``T_level_imu``. Initial state from the noisy GPS + IMU.
"""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.faults import ImuFaults
from odofuse.fusion import run_fusion
from tests.fusion.drive0020 import drive0020_inputs, rmse_2d_m

pytestmark = pytest.mark.kitti
IMU_GPS = frozenset({"imu", "gps"})
# Bounds about 1.25x the figures measured with seed 0 (in the comments). With the IMU bias
# step: smoothed 0.379 m, causal 0.603 m; the no-fault run 0.269 m, 1.41x less.
JOINT_RMSE_M = 0.34  # 0.269 m
OUTAGE_RMSE_M = 0.40  # 0.318 m inside the 40-60 s outage
EKF_RMSE_M = 0.61  # 0.483 m
JOINT_OVER_EKF = 0.70  # 0.558
BIAS_FAULT_RMSE_M, BIAS_FAULT_CAUSAL_RMSE_M = 0.46, 0.71
BIAS_FAULT_OVER_CLEAN = 1.8  # 1.41
NO_FAULT_TEST_OVER_TEST = 3.1  # at least; 3.92 (1.49 m against 0.379 m)


@pytest.fixture(scope="module")
def drive(kitti_root):
    return drive0020_inputs(kitti_root, seed=0)


def test_gps_alone_is_about_2_1_m(drive) -> None:
    inputs, truth = drive
    assert len(truth) == 1104 and inputs.init.source == "gps"
    err = rmse_2d_m(inputs.gps.p_enu_m, truth.p_world_m)
    assert 1.9 < err < 2.3


def test_joint_filter_about_0_27_m(drive) -> None:
    inputs, truth = drive
    res = run_fusion(inputs, "joint", None, IMU_GPS)
    assert rmse_2d_m(res.trajectory.p_world_m, truth.p_world_m) <= JOINT_RMSE_M
    assert res.n_gps_rejected == 0


def test_joint_filter_gps_outage_40_60_s(kitti_root) -> None:
    inputs, truth = drive0020_inputs(kitti_root, seed=0, outages_s=((40.0, 60.0),))
    res = run_fusion(inputs, "joint", None, IMU_GPS)
    inside = (truth.t_s >= 40.0) & (truth.t_s < 60.0)
    assert rmse_2d_m(res.trajectory.p_world_m, truth.p_world_m, inside) <= OUTAGE_RMSE_M


def test_joint_beats_planar_ekf(drive) -> None:
    inputs, truth = drive
    ekf = rmse_2d_m(run_fusion(inputs, "ekf", None, IMU_GPS).trajectory.p_world_m,
                    truth.p_world_m)
    joint = rmse_2d_m(run_fusion(inputs, "joint", None, IMU_GPS).trajectory.p_world_m,
                      truth.p_world_m)
    assert ekf <= EKF_RMSE_M and joint <= JOINT_OVER_EKF * ekf
    assert np.isfinite(ekf)


def test_joint_recovers_from_imu_bias_step(kitti_root, drive) -> None:
    """An IMU bias step (0.2, -0.1, 0 m/s^2 and 0.005 rad/s yaw from 10 s): the bias fault
    test re-opens the biases, the filter re-estimates them and its RMSE stays within 1.8x
    the no-fault run's; without the test the RMSE is more than 3.1x larger."""
    faults = ImuFaults(bias_step_t_s=10.0, bias_step_accel_mps2=(0.2, -0.1, 0.0),
                       bias_step_gyro_radps=(0.0, 0.0, 0.005))
    inputs, truth = drive0020_inputs(kitti_root, seed=0, imu_faults=faults)
    res = run_fusion(inputs, "joint", None, IMU_GPS)
    clean = run_fusion(drive[0], "joint", None, IMU_GPS)
    err = rmse_2d_m(res.trajectory.p_world_m, truth.p_world_m)
    err_clean = rmse_2d_m(clean.trajectory.p_world_m, truth.p_world_m)
    causal = rmse_2d_m(res.info["T_level_imu_filtered"][:, :3, 3], truth.p_world_m)
    assert err <= BIAS_FAULT_RMSE_M and err <= BIAS_FAULT_OVER_CLEAN * err_clean
    assert causal <= BIAS_FAULT_CAUSAL_RMSE_M
    assert res.info["n_bias_reopened"] >= 1 and clean.info["n_bias_reopened"] == 0
    # estimated at the end: (0.1894, -0.1054) m/s^2, 0.005122 rad/s
    np.testing.assert_allclose(res.info["accel_bias_mps2"][-1, :2], [0.2, -0.1], atol=0.014)
    np.testing.assert_allclose(res.info["gyro_bias_radps"][-1, 2], 0.005, atol=0.00016)
    off = run_fusion(inputs, "joint", {"bias_fault": {"window": 0}}, IMU_GPS)
    assert rmse_2d_m(off.trajectory.p_world_m, truth.p_world_m) > NO_FAULT_TEST_OVER_TEST * err
