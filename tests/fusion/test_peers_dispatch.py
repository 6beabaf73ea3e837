"""filterpy EKF/UKF peers, the optional GTSAM graph, FusionInputs checks and run_fusion."""

from __future__ import annotations

import builtins
import dataclasses
import importlib.util

import numpy as np
import pytest

from odofuse.core.imu import ImuBias
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import ESTIMATORS, FusionInputs, align_gps, run_fusion
from odofuse.fusion.peers import run_ekf, run_gtsam, run_ukf
from tests.fusion import synth
from tests.fusion.drive0020 import rmse_2d_m


@pytest.fixture(scope="module")
def drive() -> synth.Drive:
    return synth.circle_drive(n=200)


@pytest.fixture(scope="module")
def inputs(drive):
    return synth.inputs(drive, np.random.default_rng(0))


@pytest.mark.parametrize("run", [run_ekf, run_ukf])
def test_peers_beat_gps(run, inputs, drive) -> None:
    res = run(inputs, None, frozenset({"imu", "gps"}))
    assert rmse_2d_m(res.trajectory.p_world_m, drive.truth.p_world_m) < 0.5 * rmse_2d_m(
        inputs.gps.p_enu_m, drive.truth.p_world_m)
    assert res.spread_m.shape == (len(drive.truth),)
    vis = run(inputs, None, frozenset({"vision"}))
    assert rmse_2d_m(vis.trajectory.p_world_m, drive.truth.p_world_m) < 1.8  # 1.16 / 1.38 m


@pytest.mark.parametrize("run", [run_ekf, run_ukf])
def test_peers_subtract_the_imu_biases(run, inputs) -> None:
    """A biased IMU with its biases stated (``inputs.imu_bias``) gives the peers the track
    of the unbiased IMU."""
    bias = ImuBias(np.array([0.05, -0.02, 0.03]), np.array([1e-4, -2e-4, 5e-4]), rest_s=3.0)
    imu = dataclasses.replace(inputs.imu, accel_mps2=inputs.imu.accel_mps2 + bias.accel_mps2,
                              gyro_radps=inputs.imu.gyro_radps + bias.gyro_radps)
    biased = dataclasses.replace(inputs, imu=imu)
    sensors = frozenset({"imu", "gps"})
    clean = run(inputs, None, sensors).trajectory.p_world_m
    stated = run(dataclasses.replace(biased, imu_bias=bias), None, sensors).trajectory.p_world_m
    unstated = run(biased, None, sensors).trajectory.p_world_m
    np.testing.assert_allclose(stated, clean, atol=1e-9)
    assert np.abs(unstated - clean).max() > 0.01


def test_ekf_and_ukf_agree_closely(inputs) -> None:
    a = run_ekf(inputs, None, frozenset({"imu", "gps", "vision"}))
    b = run_ukf(inputs, None, frozenset({"imu", "gps", "vision"}))
    d = np.linalg.norm(a.trajectory.p_world_m - b.trajectory.p_world_m, axis=1)
    assert np.median(d) < 0.0067  # 0.0053 m


def test_gtsam_missing_gives_install_hint(inputs, monkeypatch) -> None:
    real_import = builtins.__import__

    def fake(name, *args, **kwargs):
        if name == "gtsam":
            raise ImportError("no gtsam")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(ConfigError, match=r"pip install odofuse\[gtsam\]"):
        run_gtsam(inputs, None, frozenset({"imu", "gps"}))


@pytest.mark.skipif(importlib.util.find_spec("gtsam") is None, reason="gtsam not installed")
def test_gtsam_graph(inputs, drive) -> None:
    res = run_fusion(inputs, "gtsam", None, {"imu", "gps"})
    assert rmse_2d_m(res.trajectory.p_world_m, drive.truth.p_world_m) < 1.0


@pytest.mark.parametrize("name", ["joint", "cascade", "ekf", "ukf"])
def test_run_fusion_dispatches(name, inputs) -> None:
    res = run_fusion(inputs, name, {"position_stages": [{"predict": "imu", "update": "gps",
                                                         "particles": 50}]}
                     if name == "cascade" else None, {"imu", "gps"}, np.random.default_rng(0))
    assert res.info["estimator"] == name
    assert len(res.trajectory) == inputs.n


def test_run_fusion_errors(inputs) -> None:
    assert set(ESTIMATORS) == {"joint", "cascade", "ekf", "ukf", "gtsam"}
    with pytest.raises(ConfigError, match="unknown 'kalman'"):
        run_fusion(inputs, "kalman")
    with pytest.raises(ConfigError, match=r"fusion.joint.bogus"):
        run_fusion(inputs, "joint", {"bogus": 1})
    with pytest.raises(ConfigError, match="lidar"):
        run_fusion(inputs, "joint", None, {"lidar"})


def test_inputs_validation(inputs) -> None:
    n = inputs.n
    with pytest.raises(FusionError, match="vo_T_prev_curr"):
        FusionInputs(inputs.t_s, inputs.init, inputs.sigmas, vo_T_prev_curr=np.zeros((n, 4, 4)),
                     T_cam0_imu=np.eye(4))
    with pytest.raises(FusionError, match="without T_cam0_imu"):
        FusionInputs(inputs.t_s, inputs.init, inputs.sigmas,
                     vo_T_prev_curr=np.tile(np.eye(4), (n - 1, 1, 1)))
    with pytest.raises(FusionError, match="unknown key 'lidar'"):
        FusionInputs(inputs.t_s, inputs.init, {"lidar": 1})
    with pytest.raises(FusionError, match="strictly increasing"):
        FusionInputs(inputs.t_s[::-1], inputs.init)
    with pytest.raises(FusionError, match="no entry for 'vision'"):
        FusionInputs(inputs.t_s, inputs.init, {}).sigma("vision")
    nan_vo = np.tile(np.eye(4), (n - 1, 1, 1))
    nan_vo[3, 0, 3] = np.nan
    inp = FusionInputs(inputs.t_s, inputs.init, vo_T_prev_curr=nan_vo, T_cam0_imu=np.eye(4))
    assert inp.vo_failed[3] and inp.vo_failed.sum() == 1  # non-finite poses count as failed
    assert inp.available() == frozenset({"vision"})


def test_align_gps() -> None:
    from odofuse.core.types import GpsFixes

    t = np.arange(10) * 0.1
    gps = GpsFixes(t[[1, 4, 5]] + 0.02, np.zeros((3, 3)), np.arange(9.0).reshape(3, 3))
    z = align_gps(t, gps)
    assert np.all(np.isnan(z[[0, 2, 3, 6, 7, 8, 9]]))
    np.testing.assert_array_equal(z[[1, 4, 5]], np.arange(9.0).reshape(3, 3))
