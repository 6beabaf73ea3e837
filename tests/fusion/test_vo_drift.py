"""VO's rotation-drift state (``fusion.joint.vo.drift_sigma_rad_per_m``,
odofuse.fusion.vo_update): its Jacobian, a drifting VO learnt against a gyro of known bias,
and what the gyro's bias prior decides where the two disagree."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.geometry import make_T, so3_exp, so3_log
from odofuse.errors import ConfigError
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.eskf import VO_DRIFT, EskfParams, EskfState
from odofuse.fusion.joint import VoUpdate
from odofuse.fusion.vo_update import vo_model
from tests.fusion import synth
from tests.fusion.fd import numeric_jacobian

VISION_IMU = frozenset({"imu", "vision"})


@pytest.mark.parametrize("seed", range(4))
def test_drift_jacobian_matches_finite_differences(seed: int) -> None:
    """With a drift in the state, every column of the rotation rows (the drift's, and the
    positions' through the step length) against finite differences."""
    rng = np.random.default_rng(seed)
    prm = EskfParams(9.81, 0.05, 3e-4, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 0.2, 0.05,
                     0.1, 0.01, 0.0, vo_drift_sigma_rad_per_m=1e-4)
    kf = EskfState(np.zeros(3), np.array([10.0, 0.0, 0.0]), so3_exp(rng.normal(size=3) * 0.3),
                   np.full(17, 0.1), prm, use_vo=True)
    kf.p = rng.normal(size=3)
    kf.R = so3_exp(rng.normal(size=3) * 0.3)
    kf.vo_drift = rng.normal(size=3) * 1e-3
    u = kf.clone_R.T @ (kf.p - kf.clone_p)
    # a measurement the state explains (a small residual, where the log's Jacobian is I)
    T = make_T((kf.clone_R.T @ kf.R) @ so3_exp(kf.vo_drift * np.linalg.norm(u))
               @ so3_exp(rng.normal(size=3) * 1e-6), u)
    _, H = vo_model(kf, T)
    H_num = numeric_jacobian(kf, lambda k: vo_model(k, T)[0], eps=1e-7)
    np.testing.assert_allclose(H[3:], H_num[3:], atol=2e-5)
    assert np.abs(H[3:, :3]).max() > 1e-4  # the step length's share, beside the drift's
    step_m = float(np.linalg.norm(T[:3, 3]))
    np.testing.assert_allclose(H[3:, VO_DRIFT], step_m * np.eye(3), atol=5e-3 * step_m**2)


def _run(drive, vo_drift: float, gyro_bias_radps: float, state_sigma: float,
         gyro_prior_radps: float):
    imu = dataclasses.replace(drive.imu, gyro_radps=drive.imu.gyro_radps
                              + np.array([0.0, 0.0, gyro_bias_radps]))
    inp = dataclasses.replace(
        synth.inputs(drive, np.random.default_rng(0), vo_sigma_m=0.01, vo_sigma_rad=1e-4),
        vo_T_prev_curr=synth.drifting_vo(drive.truth, vo_drift), imu=imu)
    params = JointParams(vo=VoUpdate(drift_sigma_rad_per_m=state_sigma,
                                     init_gyro_bias_sigma_radps=gyro_prior_radps))
    res = run_joint(inp, params, VISION_IMU)
    R_err = drive.truth.R_world_body[-1].T @ res.trajectory.R_world_body[-1]
    return res, abs(float(np.degrees(so3_log(R_err)[2])))


def test_drift_state_learns_a_drifting_vo_against_a_known_gyro() -> None:
    """VO turning 0.1 mrad too far per metre (0.1 mrad a frame, 1.6 deg over 300 m), the gyro
    exact and told so (bias prior 1e-5 rad/s): the state converges to the drift and the end
    heading follows the gyro; without the state the heading follows VO."""
    drive = synth.circle_drive(n=300)
    on, yaw_on = _run(drive, 1e-4, 0.0, 8.7e-5, 1e-5)
    off, yaw_off = _run(drive, 1e-4, 0.0, 0.0, 1e-5)
    # measured: drift 9.54e-5 rad/m; end heading error 0.072 deg with it, 1.558 without
    assert on.info["vo_drift_rad_per_m"][-1, 2] == pytest.approx(1e-4, rel=0.1)
    assert yaw_on < 0.09 and yaw_off > 1.4
    assert not off.info["vo_drift_rad_per_m"].any()
    # exact VO and gyro: nothing to learn
    exact, yaw_exact = _run(drive, 0.0, 0.0, 8.7e-5, 1e-5)
    assert np.abs(exact.info["vo_drift_rad_per_m"]).max() < 1e-8 and yaw_exact < 1e-3


def test_gyro_bias_prior_decides_who_drifts() -> None:
    """VO and the gyro disagree by the same rate whichever of them is off: exact VO with a
    gyro 0.5 mrad/s biased, and a bias prior of 1 mrad/s (wider than the drift's 0.87 mrad/s at
    10 m/s), leaves part of the gyro's bias in VO's drift. Without the state VO holds the
    heading (measured: end error 0.361 deg with the state, 0.003 without)."""
    drive = synth.circle_drive(n=300)
    on, yaw_on = _run(drive, 0.0, 5e-4, 8.7e-5, 1e-3)
    _, yaw_off = _run(drive, 0.0, 5e-4, 0.0, 1e-3)
    assert yaw_off < 0.01 and yaw_on > 0.25
    assert on.info["vo_drift_rad_per_m"][-1, 2] < -1e-5  # the gyro's bias, taken for VO's


def test_drift_settings_are_checked() -> None:
    with pytest.raises(ConfigError, match="drift_sigma_rad_per_m"):
        VoUpdate(drift_sigma_rad_per_m=-1e-4)
