"""Joint ESKF: dead reckoning, GPS fusion and gating, VO updates, constraints."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import angle_between_rotations
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import GpsUpdate, ImuNoise, Nhc, VoUpdate, Zupt
from tests.fusion import synth
from tests.fusion.drive0020 import rmse_2d_m


@pytest.fixture(scope="module")
def drive() -> synth.Drive:
    return synth.circle_drive(n=300)


FROM_EXACT_STATE = JointParams(vo=VoUpdate(align_window_s=0.0))
"""The filter from the exact initial state it is handed: the VO alignment, an estimate with
its own discretisation error (about 5e-6 rad on the circle), is tested in
``test_vo_alignment.py``."""

def test_imu_only_with_true_start_is_dead_reckoning(drive) -> None:
    inp = synth.inputs(drive, np.random.default_rng(0), vo=False)
    res = run_joint(inp, JointParams(nhc=Nhc(enabled=False), zupt=Zupt(enabled=False)),
                    frozenset({"imu"}))
    err = np.linalg.norm(res.trajectory.p_world_m - drive.truth.p_world_m, axis=1)
    assert err.max() < 0.005  # trapezoid on exact readings over 30 s / 300 m: 0.0040 m
    assert angle_between_rotations(res.trajectory.R_world_body,
                                   drive.truth.R_world_body).max() < 1.3e-7  # 9.7e-8 rad


def test_gps_fusion_beats_gps(drive) -> None:
    rng = np.random.default_rng(1)
    inp = synth.inputs(drive, rng, vo=False, gps_sigma_m=1.5)
    init = inp.init
    # start from a wrong heading / speed: the filter must converge
    from odofuse.core.geometry import rot_z
    from odofuse.core.imu import InitialState

    bad = InitialState(init.p_level_m + [1.0, -1.0, 0.0], init.v_level_mps * 0.95,
                       rot_z(np.array([0.05]))[0] @ init.R_level_imu, "gps")
    inp = FusionInputs(inp.t_s, bad, inp.sigmas, imu=inp.imu, gps=inp.gps)
    res = run_joint(inp, JointParams(), frozenset({"imu", "gps"}))
    gps_err = rmse_2d_m(inp.gps.p_enu_m, drive.truth.p_world_m)
    err = rmse_2d_m(res.trajectory.p_world_m[50:], drive.truth.p_world_m[50:])
    assert err < 0.13 * gps_err  # 0.102
    assert res.n_gps_rejected == 0
    filtered = res.info["spread_filtered_m"]
    assert np.all(filtered[1:] <= filtered[0])
    assert res.info["smoothed"] and np.all(res.spread_m <= filtered + 1e-9)


def test_gps_outliers_are_gated(drive) -> None:
    rng = np.random.default_rng(2)
    gps = synth.noisy_gps(drive.truth, rng, 1.0)
    p = np.array(gps.p_enu_m)
    bad = np.arange(100, 300, 20)
    p[bad, 0] += 40.0
    from odofuse.core.types import GpsFixes

    gps = GpsFixes(gps.t_s, gps.lla_deg_deg_m, p)
    inp = synth.inputs(drive, rng, vo=False, gps_sigma_m=1.0, gps=gps)
    res = run_joint(inp, JointParams(), frozenset({"imu", "gps"}))
    assert res.n_gps_rejected == len(bad)
    ungated = run_joint(inp, JointParams(gps=GpsUpdate(gate_prob=1.0)), frozenset({"imu", "gps"}))
    assert ungated.n_gps_rejected == 0
    truth = drive.truth.p_world_m
    assert rmse_2d_m(res.trajectory.p_world_m, truth) < 0.091 * rmse_2d_m(  # 0.0726
        ungated.trajectory.p_world_m, truth)


def test_vo_updates_track_truth(drive) -> None:
    inp = synth.inputs(drive, np.random.default_rng(3), vo_sigma_m=0.01, vo_sigma_rad=0.001)
    vo_only = run_joint(inp, JointParams(), frozenset({"vision"}))
    err = np.linalg.norm(vo_only.trajectory.p_world_m - drive.truth.p_world_m, axis=1)
    assert err.max() < 1.8  # constant-velocity model + VO over 300 m: 1.42 m
    both = run_joint(inp, JointParams(), frozenset({"imu", "vision"}))
    assert rmse_2d_m(both.trajectory.p_world_m, drive.truth.p_world_m) < 0.17  # 0.129 m


def test_exact_vo_keeps_dead_reckoning_exact(drive) -> None:
    inp = synth.inputs(drive, np.random.default_rng(0), vo_sigma_m=0.0, vo_sigma_rad=0.0)
    res = run_joint(inp, FROM_EXACT_STATE, frozenset({"imu", "vision"}))
    err = np.linalg.norm(res.trajectory.p_world_m - drive.truth.p_world_m, axis=1)
    assert err.max() < 1.1e-5  # 8.2e-6 m


def test_failed_vo_pairs_are_ignored(drive) -> None:
    rng = np.random.default_rng(4)
    inp = synth.inputs(drive, rng, vo_sigma_m=0.0, vo_sigma_rad=0.0)
    vo = np.array(inp.vo_T_prev_curr)
    failed = np.zeros(len(vo), bool)
    failed[50:60] = True
    vo[50:60, :3, 3] += 5.0  # garbage where the pairs failed
    inp = FusionInputs(inp.t_s, inp.init, inp.sigmas, imu=inp.imu, vo_T_prev_curr=vo,
                       vo_failed=failed, T_cam0_imu=inp.T_cam0_imu)
    res = run_joint(inp, FROM_EXACT_STATE, frozenset({"imu", "vision"}))
    err = np.linalg.norm(res.trajectory.p_world_m - drive.truth.p_world_m, axis=1)
    assert err.max() < 1.1e-5  # 8.3e-6 m


def test_zero_velocity_update_when_standing() -> None:
    n = 100
    t = np.arange(n) * 0.1
    from odofuse.core.imu import InitialState
    from odofuse.core.types import ImuSamples

    rng = np.random.default_rng(0)
    imu = ImuSamples(t, np.tile([0.0, 0.0, 9.81], (n, 1)) + rng.normal(0, 0.01, (n, 3)),
                     rng.normal(0, 0.001, (n, 3)))
    init = InitialState(np.zeros(3), np.array([0.3, 0.0, 0.0]), np.eye(3), "rest")
    inp = FusionInputs(t, init, synth.sigmas(), imu=imu)
    res = run_joint(inp, JointParams(), frozenset({"imu"}))
    assert res.info["n_zupt"] > 90
    assert np.linalg.norm(res.info["v_level_mps"][-1]) < 2.5e-4  # 2.0e-4 m/s
    off = run_joint(inp, JointParams(zupt=Zupt(enabled=False), nhc=Nhc(enabled=False)),
                    frozenset({"imu"}))
    assert np.linalg.norm(off.trajectory.p_world_m[-1]) > 2.3  # 2.87 m


def test_deterministic_and_errors(drive) -> None:
    inp = synth.inputs(drive, np.random.default_rng(5), vo=False)
    a = run_joint(inp, None, None)
    b = run_joint(inp, None, None)
    np.testing.assert_array_equal(a.trajectory.T_world_body, b.trajectory.T_world_body)
    with pytest.raises(FusionError, match="vision"):
        run_joint(inp, None, frozenset({"vision"}))
    with pytest.raises(ConfigError, match=r"fusion.joint.gps.gate_prob: must be in \(0, 1\]"):
        JointParams(gps=GpsUpdate(gate_prob=0.0))
    with pytest.raises(ConfigError,
                       match="fusion.joint.imu.accel_noise_density_mps2_per_sqrt_hz: must be"):
        JointParams(imu=ImuNoise(accel_noise_density_mps2_per_sqrt_hz=-1.0))
    with pytest.raises(ConfigError, match="fusion.joint.nhc: must be a Nhc, got dict"):
        JointParams(nhc={"enabled": False})  # type: ignore[arg-type]


def test_vo_noise_is_the_per_axis_sigma_in_the_imu_frame(drive) -> None:
    from odofuse.core.geometry import make_T, so3_exp
    from odofuse.core.sigma import SensorSigma

    R_cam0_imu = so3_exp(np.array([0.3, -1.2, 0.4]))
    T_ci = make_T(R_cam0_imu, np.array([0.1, -0.2, 1.0]))
    n = 3
    axes = (0.01, 0.02, 0.05)
    sig = SensorSigma(float(np.sqrt(np.mean(np.square(axes)))), 0.001, "ground_truth",
                      position_axes_m=axes)
    init = synth.true_init(drive)
    inputs = FusionInputs(np.arange(n) * 0.1, init, {"vision": sig},
                          vo_T_prev_curr=np.tile(np.eye(4), (n - 1, 1, 1)), T_cam0_imu=T_ci)
    C = inputs.vo_noise_imu()
    # the covariance of the IMU-frame translation error R^T e_cam0
    np.testing.assert_allclose(R_cam0_imu @ C[:3, :3] @ R_cam0_imu.T, np.diag(np.square(axes)),
                               atol=1e-15)
    np.testing.assert_allclose(C[3:, 3:], np.eye(3) * 1e-6)
    iso = FusionInputs(np.arange(n) * 0.1, init,
                       {"vision": SensorSigma(0.02, 0.001, "manufacturer")},
                       vo_T_prev_curr=np.tile(np.eye(4), (n - 1, 1, 1)), T_cam0_imu=T_ci)
    np.testing.assert_allclose(iso.vo_noise_imu()[:3, :3], np.eye(3) * 4e-4, atol=1e-15)
