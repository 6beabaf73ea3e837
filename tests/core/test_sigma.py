"""Sensor sigmas: ground-truth std on constructed errors, pooling, manufacturer figures."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import chain_relative, make_T, relative_T, so3_exp
from odofuse.core.gnss import GpsParams, gps_trajectory, simulate_gps
from odofuse.core.imu import ImuParams, run_dead_reckoning
from odofuse.core.sigma import (
    SensorSigma,
    calibrate,
    match_times,
    sigma_from_ground_truth,
    step_errors,
)
from odofuse.core.sigma_datasheet import (
    imu_sigma_from_datasheet,
    sigma_from_manufacturer,
    vo_sigma_from_spec,
)
from odofuse.core.types import Trajectory
from odofuse.errors import ConfigError, FusionError


def _gt(n: int, rng: np.random.Generator) -> Trajectory:
    """A smooth random drive, ``T_level_imu``."""
    steps = make_T(so3_exp(rng.normal(scale=[0.002, 0.002, 0.03], size=(n - 1, 3))),
                   np.tile([1.0, 0.0, 0.0], (n - 1, 1)) + rng.normal(scale=0.05, size=(n - 1, 3)))
    return Trajectory(np.arange(n) * 0.1, chain_relative(steps), "level", "imu")


def _perturbed_steps(gt: Trajectory, sigma_p: float, sigma_r: float, rng) -> Trajectory:
    """Chain the ground-truth increments with known per-step errors (exactly the errors)."""
    d = relative_T(gt.T_world_body)
    d_est = make_T(d[:, :3, :3] @ so3_exp(rng.normal(scale=sigma_r, size=(len(d), 3))),
                   d[:, :3, 3] + rng.normal(scale=sigma_p, size=(len(d), 3)))
    return Trajectory(gt.t_s, chain_relative(d_est, gt.T_world_body[0]), gt.world, gt.body)


def test_relative_sigma_recovers_the_constructed_std() -> None:
    rng = np.random.default_rng(0)
    gt = _gt(4001, rng)
    est = _perturbed_steps(gt, 0.05, 0.01, rng)
    s = sigma_from_ground_truth(est, gt, "relative")
    assert s.source == "ground_truth"
    assert s.position_m == pytest.approx(0.05, rel=0.03)
    assert s.orientation_rad == pytest.approx(0.01, rel=0.03)
    assert "relative" in s.detail
    # the ground truth against itself has zero error
    zero = sigma_from_ground_truth(gt, gt, "relative")
    assert zero.position_m < 1e-9 and zero.orientation_rad < 1e-9


def test_relative_errors_are_exactly_the_constructed_ones() -> None:
    rng = np.random.default_rng(1)
    gt = _gt(50, rng)
    d = relative_T(gt.T_world_body)
    dp = rng.normal(scale=0.1, size=(49, 3))
    dr = rng.normal(scale=0.01, size=(49, 3))
    est_T = chain_relative(make_T(d[:, :3, :3] @ so3_exp(dr), d[:, :3, 3] + dp))
    e_p, e_r = step_errors(Trajectory(gt.t_s, est_T, "level", "imu"), gt, "relative")
    np.testing.assert_allclose(e_p, dp, atol=1e-9)
    np.testing.assert_allclose(e_r, dr, atol=1e-9)


def test_absolute_sigma_is_horizontal_and_axes() -> None:
    rng = np.random.default_rng(2)
    gt = _gt(5000, rng)
    noise = rng.normal(scale=[1.5, 1.5, 3.0], size=(len(gt), 3)) + [0.3, 0, 0]  # plus a bias
    est = Trajectory(gt.t_s, make_T(gt.R_world_body, gt.p_world_m + noise), "level", "imu")
    s = sigma_from_ground_truth(est, gt, "absolute")  # east and north, about zero
    assert s.orientation_rad is None
    assert s.position_m == pytest.approx(np.sqrt((1.5**2 * 2 + 0.3**2) / 2), rel=0.03)
    std = sigma_from_ground_truth(est, gt, "absolute", about="mean")
    assert std.position_m == pytest.approx(1.5, rel=0.03)  # a std leaves the mean out
    all3 = sigma_from_ground_truth(est, gt, "absolute", axes=(0, 1, 2), about="mean")
    assert all3.position_m == pytest.approx(np.sqrt((1.5**2 * 2 + 9.0) / 3), rel=0.03)
    with_rot = sigma_from_ground_truth(est, gt, "absolute", orientation=True)
    assert with_rot.orientation_rad == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ConfigError, match=r"sigma\.about"):
        sigma_from_ground_truth(est, gt, "absolute", about="median")


def test_relative_sigma_about_zero_counts_a_steady_error() -> None:
    """VO under-measuring every turn by the same angle: its std is the scatter only, its
    RMS (the default) the whole error a white-noise filter must be told of."""
    rng = np.random.default_rng(6)
    gt = _gt(3001, rng)
    d = relative_T(gt.T_world_body)
    bias = np.array([0.0, 0.0, -7e-4])  # rad a step, about z
    dr = rng.normal(scale=2.5e-4, size=(len(d), 3)) + bias
    est = Trajectory(gt.t_s, chain_relative(make_T(d[:, :3, :3] @ so3_exp(dr), d[:, :3, 3]),
                                            gt.T_world_body[0]), gt.world, gt.body)
    rms = sigma_from_ground_truth(est, gt, "relative")
    std = sigma_from_ground_truth(est, gt, "relative", about="mean")
    assert std.orientation_rad == pytest.approx(2.5e-4, rel=0.05)
    assert rms.orientation_rad == pytest.approx(np.sqrt(2.5e-4**2 + 7e-4**2 / 3), rel=0.05)
    assert "RMS" in rms.detail and "std" in std.detail


def test_inconsistent_inputs_raise() -> None:
    rng = np.random.default_rng(3)
    gt = _gt(20, rng)
    other = Trajectory(gt.t_s, gt.T_world_body, "cam0_first", "cam0")
    with pytest.raises(FusionError, match="T_cam0_first_cam0"):
        sigma_from_ground_truth(other, gt, "relative")
    with pytest.raises(FusionError, match="timestamps"):
        sigma_from_ground_truth(gt.slice(slice(0, 10)), gt, "relative")
    with pytest.raises(ConfigError, match=r"sigma\.kind"):
        sigma_from_ground_truth(gt, gt, "pointwise")
    with pytest.raises(ConfigError, match=r"sigma\.source"):
        SensorSigma(1.0, None, "datasheet")


def test_match_times_with_gps_outage() -> None:
    rng = np.random.default_rng(4)
    gt = _gt(100, rng)
    keep = np.ones(100, dtype=bool)
    keep[30:50] = False
    est = Trajectory(gt.t_s[keep] + 1e-5, gt.T_world_body[keep], "level", "imu")
    e, g = match_times(est, gt)
    assert len(e) == len(g) == 80
    assert sigma_from_ground_truth(e, g, "absolute").position_m < 1e-9


def test_calibrate_pools_and_refuses_leakage() -> None:
    rng = np.random.default_rng(5)
    gt_a, gt_b = _gt(3001, rng), _gt(3001, rng)
    pairs = [(_perturbed_steps(gt_a, 0.02, 0.001, rng), gt_a),
             (_perturbed_steps(gt_b, 0.04, 0.003, rng), gt_b)]
    s = calibrate(pairs, "relative", names=["drive_a", "drive_b"], evaluated="drive_c")
    assert s.position_m == pytest.approx(np.sqrt((0.02**2 + 0.04**2) / 2), rel=0.03)
    assert s.orientation_rad == pytest.approx(np.sqrt((0.001**2 + 0.003**2) / 2), rel=0.03)
    assert "drive_a, drive_b" in s.detail
    with pytest.raises(ConfigError, match="leakage"):
        calibrate(pairs, "relative", names=["drive_a", "drive_b"], evaluated="drive_b")
    with pytest.raises(ConfigError):
        calibrate(pairs, "relative", names=["only_one"])


def test_manufacturer_sigmas() -> None:
    s = sigma_from_manufacturer(1.5, "CEP")
    assert s.source == "manufacturer" and s.position_m == pytest.approx(1.2735)
    assert sigma_from_manufacturer(2.0, "R95").position_m == pytest.approx(0.818)
    with pytest.raises(ConfigError, match=r"sigma\.unit"):
        sigma_from_manufacturer(1.0, "1sigma")
    imu = imu_sigma_from_datasheet(0.1, accel_noise_mps2_rthz=0.01, gyro_arw_rad_rts=1e-3)
    assert imu.position_m == pytest.approx(0.01 * 0.1**1.5 / np.sqrt(3))
    assert imu.orientation_rad == pytest.approx(1e-3 * np.sqrt(0.1))
    with_v = imu_sigma_from_datasheet(0.1, 0.0, 0.0, velocity_sigma_mps=0.5)
    assert with_v.position_m == pytest.approx(0.05)
    vo = vo_sigma_from_spec(1.0, drift_percent=2.0, rot_drift_deg_per_m=0.01)
    assert vo.position_m == pytest.approx(0.02)
    assert vo.orientation_rad == pytest.approx(np.radians(0.01))
    with pytest.raises(ConfigError):
        imu_sigma_from_datasheet(0.0)


@pytest.mark.kitti
def test_sigmas_on_drive_0020(kitti_root) -> None:
    """Thesis Tables 4-5 style figures for IMU dead reckoning and SPS GPS (drive 0020)."""
    from tests.core.test_imu import load_raw

    d = load_raw(kitti_root, "2011_09_30", "0020")
    gps = simulate_gps(d.gps, GpsParams(), np.random.default_rng(0))
    imu_track = run_dead_reckoning(d.imu, ImuParams(), gps=gps).trajectory
    s_imu = sigma_from_ground_truth(imu_track, d.ground_truth, "relative")
    s_gps = sigma_from_ground_truth(gps_trajectory(gps), d.ground_truth, "absolute",
                                    axes=(0, 1))
    assert s_gps.position_m == pytest.approx(1.5, rel=0.08)
    # per-step DR increments drift with the velocity error (0.098 m with the in-motion
    # alignment: the start is not levelled while moving)
    assert 0.03 < s_imu.position_m < 5.0 and 0.0 < s_imu.orientation_rad < 0.01


def test_relative_sigma_keeps_the_per_axis_stds() -> None:
    rng = np.random.default_rng(5)
    gt = _gt(3001, rng)
    d = relative_T(gt.T_world_body)
    dp = rng.normal(scale=[0.01, 0.02, 0.08], size=(len(d), 3))
    est = Trajectory(gt.t_s, chain_relative(make_T(d[:, :3, :3], d[:, :3, 3] + dp),
                                            gt.T_world_body[0]), gt.world, gt.body)
    s = sigma_from_ground_truth(est, gt, "relative")
    np.testing.assert_allclose(s.position_axes_m, [0.01, 0.02, 0.08], rtol=0.05)
    assert s.position_m == pytest.approx(np.sqrt(np.mean(np.square(s.position_axes_m))))
    assert sigma_from_ground_truth(est, gt, "relative", axes=(0, 1)).position_axes_m is None
    with pytest.raises(FusionError, match="position_axes_m"):
        SensorSigma(1.0, None, "manufacturer", position_axes_m=(1.0, -1.0, 0.0))


def test_relative_sigma_keeps_the_error_second_moment() -> None:
    """A VO that trades yaw for a lateral error: the (6, 6) second moment of ``[dp, phi]``
    is the constructed one (about zero: the mean in it), its cross term included; about the
    mean it is the covariance. No moment without orientation or three axes."""
    rng = np.random.default_rng(7)
    gt = _gt(6001, rng)
    d = relative_T(gt.T_world_body)
    yaw = rng.normal(scale=8e-4, size=len(d)) - 5e-4
    dp = np.zeros((len(d), 3))
    dp[:, 1] = -12.0 * yaw + rng.normal(scale=2e-3, size=len(d))  # lateral, 12 m depth
    dr = np.zeros((len(d), 3))
    dr[:, 2] = yaw
    est = Trajectory(gt.t_s, chain_relative(make_T(d[:, :3, :3] @ so3_exp(dr),
                                                   d[:, :3, 3] + dp), gt.T_world_body[0]),
                     gt.world, gt.body)
    M = np.asarray(sigma_from_ground_truth(est, gt, "relative").moment)
    e = np.hstack([dp, dr])
    np.testing.assert_allclose(M, e.T @ e / len(e), atol=1e-10)
    assert M[1, 5] / np.sqrt(M[1, 1] * M[5, 5]) < -0.95  # -0.985 as constructed
    C = np.asarray(sigma_from_ground_truth(est, gt, "relative", about="mean").moment)
    np.testing.assert_allclose(C, np.cov(e.T), atol=1e-10)
    assert sigma_from_ground_truth(est, gt, "relative", orientation=False).moment is None
    assert sigma_from_ground_truth(est, gt, "relative", axes=(0, 1)).moment is None
    with pytest.raises(FusionError, match=r"SensorSigma\.moment"):
        SensorSigma(0.1, 0.01, "manufacturer", moment=np.ones((3, 3)).tolist())
    with pytest.raises(FusionError, match=r"SensorSigma\.moment"):
        SensorSigma(0.1, 0.01, "manufacturer", moment=np.arange(36.0).reshape(6, 6).tolist())
