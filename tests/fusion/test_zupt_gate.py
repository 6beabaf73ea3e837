"""Joint ESKF: zero-velocity detection at walking pace, and gate recovery."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from odofuse.core.geometry import make_T, rot_z
from odofuse.core.imu import InitialState
from odofuse.core.types import ImuSamples, Trajectory
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import InitialPrior, MotionNoise, Smoother
from tests.fusion import synth
from tests.fusion.drive0020 import rmse_2d_m

G = 9.81
IMU_GPS = frozenset({"imu", "gps"})


def _pull_away(rng: np.random.Generator, rest_s: float = 5.0, accel_mps2: float = 0.3,
               cruise_mps: float = 1.2, n: int = 300, yaw: float = 0.4) -> tuple:
    """Stand ``rest_s``, pull away gently at ``accel_mps2`` to walking pace, cruise.

    IMU: exact specific force and rate plus white noise (0.005 m/s^2, 2e-4 rad/s);
    the gentle start changes ``|f|`` by only ``a^2 / 2g`` = 0.005 m/s^2.
    """
    t = np.arange(n) * 0.1
    tm = np.clip(t - rest_s, 0.0, None)
    t_acc = cruise_mps / accel_mps2
    s = np.where(tm < t_acc, 0.5 * accel_mps2 * tm**2,
                 0.5 * accel_mps2 * t_acc**2 + cruise_mps * (tm - t_acc))
    speed = np.where(tm < t_acc, accel_mps2 * tm, cruise_mps)
    a = np.where((tm > 0) & (tm < t_acc), accel_mps2, 0.0)
    u = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    p = np.outer(s, u)
    R = rot_z(np.array([yaw]))[0]
    f = np.stack([a, np.zeros(n), np.full(n, G)], axis=1) + rng.normal(0, 0.005, (n, 3))
    w = rng.normal(0, 2e-4, (n, 3))
    truth = Trajectory(t, make_T(np.tile(R, (n, 1, 1)), p), "level", "imu")
    return truth, ImuSamples(t, f, w), speed, R


def test_zupt_stops_when_the_car_pulls_away_at_walking_pace() -> None:
    rng = np.random.default_rng(11)
    truth, imu, speed, R = _pull_away(rng)
    gps = synth.noisy_gps(truth, rng, 1.5)
    init = InitialState(np.zeros(3), np.zeros(3), R, "rest")
    inp = FusionInputs(truth.t_s, init, synth.sigmas(gps_m=1.5), imu=imu, gps=gps)
    res = run_joint(inp, JointParams(), IMU_GPS)
    standing = int(np.sum(speed == 0.0))
    # ZUPTs while standing, none once the car moves (the old |f| test fired on ~all of them)
    assert standing - 5 <= res.info["n_zupt"] <= standing + 2
    v = np.linalg.norm(res.info["v_level_mps"], axis=1)
    moving = truth.t_s > 7.0
    assert np.abs(v[moving] - speed[moving]).max() < 0.15
    gps_err = rmse_2d_m(gps.p_enu_m, truth.p_world_m)
    assert rmse_2d_m(res.trajectory.p_world_m, truth.p_world_m) < 0.15 * gps_err  # 0.113


def test_zupt_still_holds_a_standing_car() -> None:
    rng = np.random.default_rng(12)
    truth, imu, speed, R = _pull_away(rng, rest_s=40.0)  # never moves
    assert not speed.any()
    gps = synth.noisy_gps(truth, rng, 1.5)
    inp = FusionInputs(truth.t_s, InitialState(np.zeros(3), np.zeros(3), R, "rest"),
                       synth.sigmas(gps_m=1.5), imu=imu, gps=gps)
    res = run_joint(inp, JointParams(), IMU_GPS)
    assert res.info["n_zupt"] >= len(truth) - 1
    assert np.linalg.norm(res.info["v_level_mps"], axis=1).max() < 0.0011  # 0.00085 m/s


def test_gate_recovery_reconverges_instead_of_locking_out() -> None:
    drive = synth.circle_drive(n=300)
    rng = np.random.default_rng(13)
    inp = synth.inputs(drive, rng, vo=False, gps_sigma_m=1.5)
    init = inp.init
    # a start 30 m off with a tight prior: every fix fails the gate at first
    bad = InitialState(init.p_level_m + [30.0, -20.0, 0.0], init.v_level_mps,
                       init.R_level_imu, "gps")
    inp = FusionInputs(inp.t_s, bad, inp.sigmas, imu=inp.imu, gps=inp.gps)
    params = JointParams(prior=InitialPrior(pos_sigma_m=1.0),
                         motion=MotionNoise(pos_rw_m_per_sqrt_s=0.0))
    res = run_joint(inp, params, IMU_GPS)
    assert res.info["n_gate_recoveries"] >= 1
    assert res.n_gps_rejected <= 3 * params.gps.max_rejects  # not a lock-out (~270)
    err = np.linalg.norm(res.trajectory.p_world_m - drive.truth.p_world_m, axis=1)
    gps_err = rmse_2d_m(inp.gps.p_enu_m, drive.truth.p_world_m)
    assert rmse_2d_m(res.trajectory.p_world_m[30:], drive.truth.p_world_m[30:]) < 0.12 * gps_err
    assert err[-50:].max() < 0.66  # 0.52 m (0.090 x GPS alone above)
    # the causal filter re-converges too
    causal = run_joint(inp, replace(params, smoother=Smoother(enabled=False)), IMU_GPS)
    err_c = np.linalg.norm(causal.trajectory.p_world_m - drive.truth.p_world_m, axis=1)
    assert err_c[-100:].max() < 1.3  # 0.97 m
