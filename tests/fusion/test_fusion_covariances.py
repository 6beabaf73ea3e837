"""The estimators' position covariances: shapes, agreement with the spread, and the joint
filter's consistency (NEES, 3-sigma coverage) on a synthetic drive whose truth is exact."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.consistency import nees
from odofuse.core.types import GpsFixes
from odofuse.fusion import JointParams, run_cascade, run_ekf, run_joint, run_ukf
from odofuse.fusion.cascade import CascadeParams, Stage
from odofuse.fusion.joint import ImuNoise, MotionNoise
from tests.fusion import synth

IMU_GPS = frozenset({"imu", "gps"})


@pytest.fixture(scope="module")
def drive() -> synth.Drive:
    return synth.circle_drive(n=300)


def _gps(drive: synth.Drive, rng: np.random.Generator, sigma_m: float,
         vertical_factor: float) -> GpsFixes:
    """White fixes with the filter's noise model: sigma horizontally, times the factor up."""
    n = len(drive.truth)
    p = drive.truth.p_world_m + rng.standard_normal((n, 3)) * (
        sigma_m * np.array([1.0, 1.0, vertical_factor]))
    return GpsFixes(drive.truth.t_s, np.zeros((n, 3)), p)


def _pooled_nees(drive: synth.Drive, params: JointParams, seeds: int = 20
                 ) -> dict[str, np.ndarray]:
    out: dict[str, list[np.ndarray]] = {"causal": [], "smoothed": []}
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        gps = _gps(drive, rng, 1.5, params.gps.vertical_factor)
        res = run_joint(synth.inputs(drive, rng, vo=False, gps_sigma_m=1.5, gps=gps), params,
                        IMU_GPS)
        causal = res.info["T_level_imu_filtered"][:, :3, 3]
        out["causal"].append(nees(causal - drive.truth.p_world_m,
                                  res.info["pos_cov_filtered_m2"]))
        out["smoothed"].append(nees(res.trajectory.p_world_m - drive.truth.p_world_m,
                                    res.pos_cov_m2))
    return {k: np.concatenate(v) for k, v in out.items()}


def test_joint_covariances_are_the_spread_and_symmetric(drive) -> None:
    rng = np.random.default_rng(0)
    res = run_joint(synth.inputs(drive, rng, vo=True), JointParams())
    for pos, pos_att, spread in ((res.pos_cov_m2, res.pos_att_cov, res.spread_m),
                                 (*res.covariances(causal=True),
                                  res.info["spread_filtered_m"])):
        assert pos.shape == (300, 3, 3) and pos_att.shape == (300, 6, 6)
        np.testing.assert_allclose(np.sqrt(np.trace(pos, axis1=1, axis2=2)), spread)
        np.testing.assert_array_equal(pos_att[:, :3, :3], pos)
        np.testing.assert_allclose(pos_att, np.swapaxes(pos_att, 1, 2), atol=1e-12)
        assert np.all(np.linalg.eigvalsh(pos_att) > -1e-12)
    # with GPS the track is absolute: no cross-covariances for an anchored track
    assert res.anchor_cross_covariance(0) is None


def test_joint_without_gps_gives_the_cross_covariances_with_the_first_frame(drive) -> None:
    rng = np.random.default_rng(1)
    res = run_joint(synth.inputs(drive, rng, vo=True), JointParams(),
                    frozenset({"imu", "vision"}))
    for causal in (False, True):
        cross = res.anchor_cross_covariance(0, causal=causal)
        _, pos_att = res.covariances(causal=causal)
        assert cross.shape == (300, 6, 6)
        np.testing.assert_allclose(cross[0], pos_att[0], atol=1e-12)
    assert res.anchor_cross_covariance(5) is None
    # the initial position error is unobservable without GPS: every frame carries it whole
    cross = res.anchor_cross_covariance(0, causal=True)
    np.testing.assert_allclose(cross[:, :3, :3].diagonal(axis1=1, axis2=2)[:, :2],
                               res.covariances(causal=True)[1][0, :2, :2].diagonal()[None]
                               .repeat(300, 0), rtol=1e-6)


def test_joint_imu_gps_is_consistent_where_its_model_holds(drive) -> None:
    """Exact IMU readings, told as nearly exact; white GPS with the filter's sigmas: the
    causal and smoothed NEES are near 3 (measured over 20 seeds: 2.81 and 3.07), 3-sigma
    coverage in [0.95, 0.999] (0.983, 0.951)."""
    prm = JointParams(imu=ImuNoise(accel_noise_density_mps2_per_sqrt_hz=1e-4,
                                   gyro_noise_density_radps_per_sqrt_hz=1e-6),
                      motion=MotionNoise(pos_rw_m_per_sqrt_s=0.0))
    d2 = _pooled_nees(drive, prm)
    assert 2.3 < np.mean(d2["causal"]) < 3.5
    assert 0.95 <= np.mean(d2["causal"] <= 9.0) <= 0.999
    assert 2.5 < np.mean(d2["smoothed"]) < 3.8
    assert 0.94 <= np.mean(d2["smoothed"] <= 9.0) <= 0.999


def test_joint_imu_gps_default_settings_coverage(drive) -> None:
    """The default settings add process noise the exact drive does not have (position
    random walk, accelerometer noise): a little wide, inside the bounds (measured: causal
    NEES 2.58, coverage 0.989)."""
    d2 = _pooled_nees(drive, JointParams())
    assert 2.05 < np.mean(d2["causal"]) < 3.2
    assert 0.95 <= np.mean(d2["causal"] <= 9.0) <= 0.999


@pytest.mark.parametrize("run", [run_ekf, run_ukf])
def test_peer_covariances(drive, run) -> None:
    rng = np.random.default_rng(2)
    res = run(synth.inputs(drive, rng, vo=False), None, IMU_GPS)
    np.testing.assert_allclose(np.sqrt(np.trace(res.pos_cov_m2, axis1=1, axis2=2)),
                               res.spread_m)
    P = res.pos_att_cov
    assert P.shape == (300, 6, 6)
    assert np.all(P[:, 3:5] == 0.0) and np.all(P[:, :, 3:5] == 0.0)  # no roll/pitch stated
    assert np.all(P[:, 5, 5] > 0.0)  # the yaw's
    assert res.covariances(causal=True)[0] is res.pos_cov_m2  # a filter: causal itself


def test_cascade_covariance_is_the_weighted_cloud(drive) -> None:
    rng = np.random.default_rng(3)
    inp = synth.inputs(drive, rng, vo=False)
    prm = CascadeParams(position_stages=(Stage("imu", "gps", 300),), orientation_stages=())
    res = run_cascade(inp, prm, IMU_GPS, np.random.default_rng(4))
    np.testing.assert_allclose(np.sqrt(np.trace(res.pos_cov_m2, axis1=1, axis2=2)),
                               res.spread_m)
    assert res.pos_att_cov is None
    # no position stage ran: the position is the IMU track, with no covariance
    single = run_cascade(inp, CascadeParams(position_stages=(), orientation_stages=()),
                         frozenset({"imu"}), np.random.default_rng(4))
    assert single.pos_cov_m2 is None
