"""The VO measurement with VO's boresight and scale (odofuse.fusion.vo_update), and the
filter's start from the IMU's rest biases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.geometry import inv_T, make_T, relative_T, rot_z, so3_exp
from odofuse.core.imu import ImuBias
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.eskf import VO_BORE, VO_SCALE, EskfParams, EskfState
from odofuse.fusion.joint import VoUpdate
from odofuse.fusion.joint.filter import make_filter
from odofuse.fusion.joint.prior import initial_sigmas
from odofuse.fusion.vo_update import vo_model
from tests.fusion import synth
from tests.fusion.fd import numeric_jacobian


def _params(bore_sigma_rad: float) -> EskfParams:
    return EskfParams(9.81, 0.05, 3e-4, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 0.2, 0.05,
                      0.1, 0.01, 0.0, vo_bore_sigma_rad=bore_sigma_rad, vo_scale_sigma=0.01)


@pytest.mark.parametrize("seed", range(5))
def test_vo_jacobian_matches_finite_differences(seed: int) -> None:
    """The translation rows (boresight and scale columns included) to first order; the rotation rows
    at a small rotation residual (their Jacobian drops the log's second-order terms)."""
    rng = np.random.default_rng(seed)
    kf = EskfState(np.zeros(3), np.array([10.0, 0.0, 0.0]), so3_exp(rng.normal(size=3) * 0.3),
                   np.full(17, 0.1), _params(0.0175), use_vo=True)
    kf.p = rng.normal(size=3)
    kf.R = so3_exp(rng.normal(size=3) * 0.3)
    kf.vo_bore = rng.normal(size=2) * 0.01
    kf.vo_scale = rng.normal(size=1) * 0.01
    T = make_T((kf.clone_R.T @ kf.R) @ so3_exp(rng.normal(size=3) * 1e-4),
               kf.clone_R.T @ (kf.p - kf.clone_p) + rng.normal(size=3) * 0.01)
    _, H = vo_model(kf, T)
    H_num = numeric_jacobian(kf, lambda k: vo_model(k, T)[0])
    np.testing.assert_allclose(H[:3], H_num[:3], atol=2e-4)
    np.testing.assert_allclose(H[3:], H_num[3:], atol=1e-3)
    assert np.abs(H[:3, VO_BORE]).max() > 0.1  # the boresight moves the translation
    assert np.abs(H[:3, VO_SCALE]).max() > 0.1  # and so does the scale


def _yawed_vo(truth, yaw_rad: float) -> np.ndarray:
    """cam0 VO steps of the true motion whose translation, in the IMU frame, is turned by
    ``yaw_rad`` about the IMU's z axis (what a yawed camera-IMU rotation does to it)."""
    T_ii = relative_T(truth.T_world_body)
    T_ii[:, :3, 3] = T_ii[:, :3, 3] @ np.reshape(rot_z(yaw_rad), (3, 3)).T
    return synth.T_CAM0_IMU @ T_ii @ inv_T(synth.T_CAM0_IMU)


def _vision_imu(drive, vo_T: np.ndarray, bore_sigma_rad: float, scale_sigma: float = 0.0,
                gps: bool = False, bore_pitch: bool = True):
    inp = dataclasses.replace(synth.inputs(drive, np.random.default_rng(0)), vo_T_prev_curr=vo_T)
    params = JointParams(vo=VoUpdate(gyro_priors="imu", bore_sigma_rad=bore_sigma_rad,
                                     scale_sigma=scale_sigma, bore_pitch=bore_pitch))
    return run_joint(inp, params, frozenset({"imu", "vision"} | ({"gps"} if gps else set())))


def test_boresight_learns_a_yawed_vo() -> None:
    """VO whose direction of travel is 0.5 deg off the IMU's: the yaw boresight converges to
    it, and the track keeps the truth's direction where without the state it drifts aside.
    Exact VO of the true motion leaves the boresight at zero."""
    drive = synth.circle_drive(n=300)
    yaw = np.radians(0.5)
    on = _vision_imu(drive, _yawed_vo(drive.truth, yaw), 0.0175)
    off = _vision_imu(drive, _yawed_vo(drive.truth, yaw), 0.0)
    exact = _vision_imu(drive, _yawed_vo(drive.truth, 0.0), 0.0175)
    bore = on.info["vo_bore_pitch_yaw_rad"]
    # measured: yaw 0.491 deg at the end, pitch 5e-6 deg; exact VO: at most 1.4e-7 deg
    assert np.degrees(bore[-1, 1]) == pytest.approx(0.5, abs=0.012)
    assert abs(np.degrees(bore[-1, 0])) < 1e-3
    assert np.abs(np.degrees(exact.info["vo_bore_pitch_yaw_rad"])).max() < 1e-5

    def end_error_m(res) -> float:
        return float(np.linalg.norm(res.trajectory.p_world_m[-1] - drive.truth.p_world_m[-1]))

    # measured: 0.023 m with the boresight, 1.31 m without (300 m of circle)
    assert end_error_m(on) < 0.029 and end_error_m(off) > 1.0
    assert not off.info["vo_bore_pitch_yaw_rad"].any()
    yaw_only = _vision_imu(drive, _yawed_vo(drive.truth, yaw), 0.0175, bore_pitch=False)
    assert not yaw_only.info["vo_bore_pitch_yaw_rad"][:, 0].any()
    assert np.degrees(yaw_only.info["vo_bore_pitch_yaw_rad"][-1, 1]) == pytest.approx(
        0.5, abs=0.012)


def test_vo_scale_learns_a_long_vo() -> None:
    """VO that reads 1 % more motion than there is (a baseline 1 % long), fused with the IMU
    and GPS: the scale state converges to it, and the track follows the truth where without
    the state VO pulls it ahead of the fixes."""
    drive = synth.circle_drive(n=300)
    vo_T = _yawed_vo(drive.truth, 0.0)
    vo_T[:, :3, 3] *= 1.01
    on = _vision_imu(drive, vo_T, 0.0, scale_sigma=0.02, gps=True)
    off = _vision_imu(drive, vo_T, 0.0, gps=True)
    exact = _vision_imu(drive, _yawed_vo(drive.truth, 0.0), 0.0, scale_sigma=0.02, gps=True)
    assert not off.info["vo_scale"].any()
    assert np.abs(exact.info["vo_scale"]).max() < 2e-4

    def rms_m(res) -> float:
        e = res.trajectory.p_world_m - drive.truth.p_world_m
        return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))

    # measured: scale 0.00991; RMS 0.132 m with the state, 0.363 m without, 0.131 m with
    # exact VO
    assert on.info["vo_scale"][-1] == pytest.approx(0.01, abs=0.001)
    assert rms_m(on) < 1.25 * rms_m(exact) and rms_m(off) > 2.0 * rms_m(on)


def test_filter_starts_from_the_rest_biases() -> None:
    """The joint filter's initial biases are the ones IMU alone subtracted; their measured
    stds floor the filter's bias stds (a fixed-bias IMU grade keeps 0 only where no rest
    measured them)."""
    drive = synth.circle_drive(n=100)
    bias = ImuBias(np.array([0.01, -0.02, 0.03]), np.array([1e-4, 2e-4, -3e-4]), rest_s=4.0,
                   accel_sigma_mps2=0.002, gyro_sigma_radps=5e-5)
    params = JointParams()
    filt = make_filter(synth.true_init(drive), params, use_imu=True, use_vo=False,
                       use_gps=False, imu_bias=bias)
    np.testing.assert_array_equal(filt.kf.bg, bias.gyro_radps)
    np.testing.assert_array_equal(filt.kf.ba, bias.accel_mps2)
    s = initial_sigmas(synth.true_init(drive), params, None, False, bias)
    assert params.imu.init_gyro_bias_sigma_radps == 0.0
    np.testing.assert_allclose(s[12:15], 5e-5)
    np.testing.assert_allclose(s[9:12], 0.002)
    unmeasured = ImuBias(np.zeros(3), np.zeros(3))
    assert not initial_sigmas(synth.true_init(drive), params, None, False, unmeasured)[9:15].any()
    # a biased IMU: dead reckoning from the rest biases stays on the circle, from zero not
    imu = dataclasses.replace(drive.imu, accel_mps2=drive.imu.accel_mps2 + bias.accel_mps2,
                              gyro_radps=drive.imu.gyro_radps + bias.gyro_radps)
    inp = dataclasses.replace(synth.inputs(drive, np.random.default_rng(0), vo=False), imu=imu)
    sensors = frozenset({"imu"})
    with_bias = run_joint(dataclasses.replace(inp, imu_bias=bias), params, sensors)
    without = run_joint(inp, params, sensors)
    err = [float(np.linalg.norm(r.trajectory.p_world_m[-1] - drive.truth.p_world_m[-1]))
           for r in (with_bias, without)]
    assert err[0] < 0.1 * err[1]


def test_vo_noise_moment_keeps_the_cross_terms() -> None:
    """``vo.noise=moment``: the vision sigma's second moment turned into the IMU frame, the
    yaw-lateral cross term with it; a sigma without one falls back to the per-axis stds."""
    from odofuse.core.sigma import SensorSigma
    from odofuse.fusion.vo_frames import vo_cov_in_imu, vo_noise_imu

    M = np.diag([1e-4, 4e-6, 9e-4, 1e-7, 4e-7, 1e-7])
    M[0, 4] = M[4, 0] = -0.9 * np.sqrt(1e-4 * 4e-7)  # cam0 lateral x, yaw about cam0 y
    sig = SensorSigma(0.02, 4e-4, "ground_truth", position_axes_m=(0.01, 0.002, 0.03),
                      moment=M.tolist())
    C = vo_noise_imu(sig, synth.T_CAM0_IMU, moment=True)
    np.testing.assert_allclose(C, vo_cov_in_imu(M, np.eye(4), synth.T_CAM0_IMU))
    # cam0 x = -imu y and cam0 y = -imu z: the cross term lands on (imu y, imu z)
    assert C[1, 5] / np.sqrt(C[1, 1] * C[5, 5]) == pytest.approx(-0.9, abs=0.05)
    plain = vo_noise_imu(sig, synth.T_CAM0_IMU)
    np.testing.assert_allclose(plain, vo_noise_imu(dataclasses.replace(sig, moment=None),
                                                   synth.T_CAM0_IMU, moment=True))
    assert plain[1, 5] == 0.0
