"""The gyro's bias prior about the vertical with VO
(``fusion.joint.vo.init_gyro_yaw_bias_sigma_radps``, odofuse.fusion.joint.prior.gyro_bias_cov):
its covariance, and which sensor then holds the heading where VO and the gyro disagree."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.geometry import so3_exp, so3_log
from odofuse.core.imu.state import ImuBias
from odofuse.errors import ConfigError
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.eskf import GYRO_BIAS
from odofuse.fusion.joint import JointFilter, VoUpdate
from odofuse.fusion.joint.prior import gyro_bias_cov, with_gyro_priors, with_imu_grade
from tests.fusion import synth

VISION_IMU = frozenset({"imu", "vision"})


def _params(yaw: float | None, horizontal: float = 1e-3) -> JointParams:
    return JointParams(vo=VoUpdate(init_gyro_bias_sigma_radps=horizontal,
                                   init_gyro_yaw_bias_sigma_radps=yaw))


@pytest.mark.parametrize("seed", range(4))
def test_the_covariance_has_the_yaw_figure_about_the_level_vertical(seed: int) -> None:
    """For any initial attitude, the bias's variance along the IMU-frame direction of the
    level vertical is the yaw figure squared, and along the level horizontals the other."""
    rng = np.random.default_rng(seed)
    init = synth.true_init(synth.circle_drive(n=10))
    init = dataclasses.replace(init, R_level_imu=so3_exp(rng.normal(size=3) * 0.5))
    B = gyro_bias_cov(init, _params(2e-5), use_vo=True)
    assert B is not None
    R = init.R_level_imu
    up, east = R.T @ np.array([0.0, 0.0, 1.0]), R.T @ np.array([1.0, 0.0, 0.0])
    assert up @ B @ up == pytest.approx(2e-5**2, rel=1e-9)
    assert east @ B @ east == pytest.approx(1e-3**2, rel=1e-9)
    np.testing.assert_allclose(B, B.T, atol=1e-20)


def test_no_yaw_figure_or_no_vo_keeps_the_diagonal() -> None:
    init = synth.true_init(synth.circle_drive(n=10))
    assert gyro_bias_cov(init, _params(None), use_vo=True) is None
    assert gyro_bias_cov(init, _params(2e-5), use_vo=False) is None
    # vo.gyro_priors=imu takes the IMU's own grade on every axis
    imu = with_gyro_priors(dataclasses.replace(
        _params(2e-5), vo=dataclasses.replace(_params(2e-5).vo, gyro_priors="imu")))
    assert gyro_bias_cov(init, imu, use_vo=True) is None


def test_a_rest_bias_floors_the_yaw_figure() -> None:
    """A bias measured at rest is no more exact than the std of its mean, about the
    vertical too."""
    init = synth.true_init(synth.circle_drive(n=10))
    bias = ImuBias(np.zeros(3), np.zeros(3), rest_s=3.0, accel_sigma_mps2=1e-3,
                   gyro_sigma_radps=5e-5)
    B = gyro_bias_cov(init, _params(1e-5), use_vo=True, imu_bias=bias)
    assert B is not None
    assert np.sqrt(B[2, 2]) == pytest.approx(5e-5)


def test_the_filter_starts_from_that_covariance() -> None:
    drive = synth.circle_drive(n=10)
    inp = synth.inputs(drive, np.random.default_rng(0))
    filt = JointFilter(inp.init, _params(2e-5), use_imu=True, use_vo=True, use_gps=False,
                       vo_sigma_pos_m=0.01, vo_sigma_rot_rad=1e-4)
    np.testing.assert_allclose(filt.kf.P[GYRO_BIAS, GYRO_BIAS],
                               gyro_bias_cov(inp.init, _params(2e-5), use_vo=True))


def _end_yaw_deg(drive, params: JointParams, vo_drift_rad_per_m: float,
                 gyro_bias_radps: np.ndarray) -> tuple[float, np.ndarray]:
    """End heading error (deg) and end gyro bias (rad/s) of vision+IMU with VO drifting
    ``vo_drift_rad_per_m`` about the vertical and the gyro off by ``gyro_bias_radps``. VO's
    rotation sigma is 1 mrad a frame, about what a 2 s horizon gives a drifting VO (decision
    0030): frame by frame the gyro (0.32 mrad) is the better sensor."""
    imu = dataclasses.replace(drive.imu, gyro_radps=drive.imu.gyro_radps + gyro_bias_radps)
    inp = dataclasses.replace(
        synth.inputs(drive, np.random.default_rng(0), vo_sigma_m=0.01, vo_sigma_rad=1e-3),
        vo_T_prev_curr=synth.drifting_vo(drive.truth, vo_drift_rad_per_m), imu=imu)
    res = run_joint(inp, params, VISION_IMU)
    R_err = drive.truth.R_world_body[-1].T @ res.trajectory.R_world_body[-1]
    return abs(float(np.degrees(so3_log(R_err)[2]))), res.info["gyro_bias_radps"][-1]


def test_a_tight_yaw_prior_keeps_vos_heading_drift_out() -> None:
    """VO turning 0.1 mrad too far per metre (1.7 deg over the 300 m circle), the gyro exact:
    with the loose prior on every axis the filter takes most of the drift for a gyro bias
    and the heading follows VO; with a navigation-grade prior about the vertical it follows
    the gyro (measured: end heading error 1.286 deg loose, 0.156 deg tight; bias -7.3e-4
    and -2.7e-7 rad/s)."""
    drive = synth.circle_drive(n=300)
    loose, b_loose = _end_yaw_deg(drive, _params(None), 1e-4, np.zeros(3))
    tight, b_tight = _end_yaw_deg(drive, _params(1e-5), 1e-4, np.zeros(3))
    assert loose > 1.0 and b_loose[2] < -5e-4
    assert tight < 0.2 and abs(b_tight[2]) < 1e-5


def test_the_horizontal_bias_is_still_learnt() -> None:
    """Exact VO, a gyro biased 0.5 mrad/s about its x axis (the roll, level here): the yaw
    prior leaves that axis free, so the filter learns most of the bias within the 30 s
    (measured: 4.29e-4 rad/s, and 4e-8 about the vertical)."""
    drive = synth.circle_drive(n=300)
    bias = np.array([5e-4, 0.0, 0.0])
    _, learnt = _end_yaw_deg(drive, _params(1e-5), 0.0, bias)
    assert 3.6e-4 < learnt[0] < 5.5e-4
    assert abs(learnt[2]) < 1e-5


def test_a_bad_figure_names_its_key() -> None:
    with pytest.raises(ConfigError, match="init_gyro_yaw_bias_sigma_radps"):
        VoUpdate(init_gyro_yaw_bias_sigma_radps=-1e-5)
    with pytest.raises(ConfigError, match="init_gyro_yaw_bias_sigma_radps"):
        VoUpdate(init_gyro_yaw_bias_sigma_radps=float("nan"))


def test_with_imu_grade_fills_only_an_unset_figure() -> None:
    """A grade fills the unset yaw figure with its turn-on and in-run bias; a figure that is
    set, and no grade, leave the settings as they are."""
    graded = with_imu_grade(JointParams(), "tactical_mems")
    assert graded.vo.init_gyro_yaw_bias_sigma_radps == pytest.approx(
        np.radians(np.hypot(36.0, 5.1)) / 3600.0)
    assert with_imu_grade(JointParams(), None) == JointParams()
    assert with_imu_grade(_params(3e-4), "oxts_rt3003") == _params(3e-4)
    with pytest.raises(ConfigError, match="imu_grade"):
        with_imu_grade(JointParams(), "mems")
