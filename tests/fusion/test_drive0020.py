"""Accuracy on real KITTI data: raw 2011_09_30_drive_0020 (1104 frames, 1.2 km), IMU + GPS.

GPS: the RTK-grade OXTS fixes degraded with 1.5 m per horizontal axis (GpsParams, seed 0).
Ground truth: the OXTS pose ``T_level_imu``. Initial state from the noisy GPS + IMU.
"""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.fusion import run_fusion
from tests.fusion.drive0020 import drive0020_inputs, rmse_2d_m

pytestmark = pytest.mark.kitti
IMU_GPS = frozenset({"imu", "gps"})


@pytest.fixture(scope="module")
def drive(kitti_root):
    return drive0020_inputs(kitti_root, seed=0)


def test_gps_alone_is_about_2_1_m(drive) -> None:
    inputs, truth = drive
    assert len(truth) == 1104 and inputs.init.source == "gps"
    err = rmse_2d_m(inputs.gps.p_enu_m, truth.p_world_m)
    assert 1.9 < err < 2.3


def test_joint_filter_under_half_a_metre(drive) -> None:
    inputs, truth = drive
    res = run_fusion(inputs, "joint", None, IMU_GPS)
    assert rmse_2d_m(res.trajectory.p_world_m, truth.p_world_m) <= 0.5
    assert res.n_gps_rejected == 0


def test_joint_filter_gps_outage_40_60_s(kitti_root) -> None:
    inputs, truth = drive0020_inputs(kitti_root, seed=0, outages_s=((40.0, 60.0),))
    res = run_fusion(inputs, "joint", None, IMU_GPS)
    inside = (truth.t_s >= 40.0) & (truth.t_s < 60.0)
    assert rmse_2d_m(res.trajectory.p_world_m, truth.p_world_m, inside) <= 2.0


def test_joint_beats_planar_ekf(drive) -> None:
    inputs, truth = drive
    ekf = rmse_2d_m(run_fusion(inputs, "ekf", None, IMU_GPS).trajectory.p_world_m,
                    truth.p_world_m)
    joint = rmse_2d_m(run_fusion(inputs, "joint", None, IMU_GPS).trajectory.p_world_m,
                      truth.p_world_m)
    assert ekf < 0.75 and joint < ekf
    assert np.isfinite(ekf)
