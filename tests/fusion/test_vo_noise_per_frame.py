"""Per-frame VO covariance in the joint filter: the cam0-to-IMU map and the options."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from odofuse.core.geometry import make_T, so3_exp, so3_log
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import ImuNoise, VoUpdate
from odofuse.fusion.vo_frames import vo_cov_in_imu, vo_in_imu
from tests.fusion import synth


def _perturb(T: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``[R exp(phi), t + dt]`` of ``T = [R, t]``, ``xi = [dt, phi]``."""
    return make_T(T[:3, :3] @ so3_exp(xi[3:]), T[:3, 3] + xi[:3])


def _xi(T_ref: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``[dt, phi]`` with ``T = [R exp(phi), t + dt]`` of ``T_ref = [R, t]``."""
    return np.r_[T[:3, 3] - T_ref[:3, 3], so3_log(T_ref[:3, :3].T @ T[:3, :3])]


def _B(T_pc: np.ndarray, T_ci: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """(6, 6) map of a cam0 step error to the IMU step error, by central differences."""
    ref = vo_in_imu(T_pc, T_ci)
    cols = []
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        cols.append((_xi(ref, vo_in_imu(_perturb(T_pc, e), T_ci))
                     - _xi(ref, vo_in_imu(_perturb(T_pc, -e), T_ci))) / (2 * h))
    return np.array(cols).T


def test_cov_in_imu_is_the_first_order_map_of_the_step_error() -> None:
    """``vo_cov_in_imu(C) = B C B^T`` with ``B`` the finite-difference map of a cam0 step's
    ``[dt, phi]`` to its IMU step's, lever arm included."""
    rng = np.random.default_rng(11)
    T_ci = make_T(so3_exp(np.array([0.3, -1.2, 0.4])), np.array([1.1, -0.3, 0.7]))
    T_pc = make_T(so3_exp(np.array([0.01, -0.05, 0.02])), np.array([0.1, 0.02, 1.3]))
    A = rng.normal(size=(6, 6))
    C = A @ A.T * 1e-4
    B = _B(T_pc, T_ci)
    np.testing.assert_allclose(vo_cov_in_imu(C, T_pc, T_ci), B @ C @ B.T, rtol=1e-6,
                               atol=1e-12)
    # without a lever arm the map is the rotation of both blocks
    T_c0 = make_T(T_ci[:3, :3], np.zeros(3))
    R = T_ci[:3, :3]
    Bd = np.zeros((6, 6))
    Bd[:3, :3] = Bd[3:, 3:] = R.T
    np.testing.assert_allclose(vo_cov_in_imu(C, T_pc, T_c0), Bd @ C @ Bd.T, atol=1e-15)


@pytest.fixture(scope="module")
def drive() -> synth.Drive:
    return synth.circle_drive(n=120)


def _with_cov(inp: FusionInputs, cov: np.ndarray | None) -> FusionInputs:
    return FusionInputs(inp.t_s, inp.init, inp.sigmas, imu=inp.imu,
                        vo_T_prev_curr=inp.vo_T_prev_curr, vo_failed=inp.vo_failed,
                        T_cam0_imu=inp.T_cam0_imu, vo_cov_prev_curr=cov)


def test_per_frame_noise_equal_to_the_calibrated_gives_the_same_track(drive) -> None:
    """Per-frame cam0 covariances that map to the calibrated IMU-frame noise give the
    calibrated filter's track; a scale of 4 on them gives another track."""
    inp = synth.inputs(drive, np.random.default_rng(2), vo_sigma_m=0.02, vo_sigma_rad=0.002)
    C_imu = inp.vo_noise_imu()
    cov = np.stack([np.linalg.solve(B, np.linalg.solve(B, C_imu).T)  # B^-1 C B^-T
                    for B in (_B(T, inp.T_cam0_imu) for T in inp.vo_T_prev_curr)])
    cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    per = _with_cov(inp, cov)
    sensors = frozenset({"imu", "vision"})
    a = run_joint(inp, JointParams(), sensors)
    b = run_joint(per, JointParams(vo=VoUpdate(noise="per_frame")), sensors)
    np.testing.assert_allclose(b.trajectory.T_world_body, a.trajectory.T_world_body,
                               atol=1e-7)
    c = run_joint(per, JointParams(vo=VoUpdate(noise="per_frame", noise_scale=4.0)), sensors)
    assert np.abs(c.trajectory.p_world_m - a.trajectory.p_world_m).max() > 1e-4


def test_frames_without_a_covariance_use_the_calibrated_noise(drive) -> None:
    """A NaN per-frame covariance falls back to the calibrated noise: all-NaN covariances
    give the calibrated track exactly."""
    inp = synth.inputs(drive, np.random.default_rng(2))
    nan = np.full((len(inp.vo_T_prev_curr), 6, 6), np.nan)
    sensors = frozenset({"imu", "vision"})
    a = run_joint(inp, JointParams(), sensors)
    b = run_joint(_with_cov(inp, nan), JointParams(vo=VoUpdate(noise="per_frame")), sensors)
    np.testing.assert_array_equal(a.trajectory.T_world_body, b.trajectory.T_world_body)


def test_gyro_priors_of_the_imu_grade(drive) -> None:
    """``fusion.joint.vo.gyro_priors=imu`` is the filter with the VO gyro noise and bias
    prior set to the ones without VO."""
    inp = synth.inputs(drive, np.random.default_rng(3))
    sensors = frozenset({"imu", "vision"})
    p = JointParams(imu=ImuNoise(gyro_noise_density_radps_per_sqrt_hz=2e-4,
                                 init_gyro_bias_sigma_radps=1e-5))
    a = run_joint(inp, replace(p, vo=VoUpdate(gyro_priors="imu")), sensors)
    b = run_joint(inp, replace(p, vo=VoUpdate(gyro_noise_density_radps_per_sqrt_hz=2e-4,
                                              init_gyro_bias_sigma_radps=1e-5)), sensors)
    c = run_joint(inp, p, sensors)
    np.testing.assert_array_equal(a.trajectory.T_world_body, b.trajectory.T_world_body)
    assert np.abs(c.trajectory.p_world_m - a.trajectory.p_world_m).max() > 1e-6


def test_option_errors(drive) -> None:
    """Unknown option values and a per-frame run without covariances are refused by name."""
    with pytest.raises(ConfigError, match="fusion.joint.vo.noise: must be one of"):
        JointParams(vo=VoUpdate(noise="diagonal"))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="fusion.joint.vo.noise_scale: must be > 0"):
        JointParams(vo=VoUpdate(noise_scale=0.0))
    with pytest.raises(ConfigError, match="fusion.joint.vo.gyro_priors"):
        JointParams(vo=VoUpdate(gyro_priors="gps"))  # type: ignore[arg-type]
    inp = synth.inputs(drive, np.random.default_rng(2))
    with pytest.raises(FusionError, match="vo_cov_prev_curr"):
        run_joint(inp, JointParams(vo=VoUpdate(noise="per_frame")), frozenset({"imu", "vision"}))
    with pytest.raises(FusionError, match="vo_cov_prev_curr"):
        _with_cov(inp, np.zeros((3, 6, 6)))
