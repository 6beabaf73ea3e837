"""Joint ESKF with a forward-speed sensor: the update's Jacobian, the scale-factor state,
the along-track error through a GPS outage, and the errors of a wrong set-up."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import so3_exp
from odofuse.core.types import GpsFixes, ImuSamples, SpeedSamples
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import JointParams, run_fusion, run_joint
from odofuse.fusion.eskf import N_BASE, N_CLONE, EskfState, boxminus, boxplus
from odofuse.fusion.inputs import FusionInputs, align_speed
from odofuse.fusion.joint import SpeedUpdate, eskf_params
from tests.fusion import synth


@pytest.fixture(scope="module")
def drive() -> synth.Drive:
    return synth.circle_drive(n=600)


def _speed(drive: synth.Drive, scale_error: float, noise_mps: float,
           rng: np.random.Generator) -> SpeedSamples:
    v = np.linalg.norm(drive.v_level_mps, axis=1)
    return SpeedSamples(drive.truth.t_s, v * (1.0 + scale_error)
                        + rng.normal(0.0, noise_mps, len(v)))


def _state(use_vo: bool) -> EskfState:
    rng = np.random.default_rng(0)
    kf = EskfState(rng.normal(size=3), rng.normal(size=3) * 5, so3_exp(rng.normal(size=3)),
                   np.full(N_BASE, 0.1), eskf_params(JointParams(), use_vo), use_vo,
                   use_speed=True)
    kf.speed_scale = np.array([0.03])
    return kf


@pytest.mark.parametrize("use_vo", [False, True])
def test_speed_jacobian_matches_finite_differences(use_vo: bool) -> None:
    kf = _state(use_vo)
    assert kf.n == (N_CLONE if use_vo else N_BASE) + 1
    h0, H = kf.speed_model()
    x0 = kf.nominal()
    num = np.zeros(kf.n)
    eps = 1e-6
    for i in range(kf.n):
        dx = np.zeros(kf.n)
        dx[i] = eps
        kf._inject(dx)
        num[i] = (kf.speed_model()[0] - h0) / eps
        kf.set_nominal(x0._replace(speed_scale=x0.speed_scale.copy()))
    np.testing.assert_allclose(H[0], num, atol=1e-5)


@pytest.mark.parametrize("use_vo", [False, True])
def test_boxplus_and_boxminus_carry_the_scale(use_vo: bool) -> None:
    kf = _state(use_vo)
    x = kf.nominal()
    dx = np.random.default_rng(1).normal(size=kf.n) * 1e-2
    np.testing.assert_allclose(boxminus(boxplus(x, dx), x, kf.n), dx, atol=1e-12)
    assert boxplus(x, dx).speed_scale[0] == pytest.approx(0.03 + dx[-1])


def test_scale_factor_is_estimated_with_gps(drive) -> None:
    rng = np.random.default_rng(2)
    inp = synth.inputs(drive, rng, vo=False, gps_sigma_m=1.5)
    inp = FusionInputs(inp.t_s, inp.init, inp.sigmas, imu=inp.imu, gps=inp.gps,
                       speed=_speed(drive, 0.03, 0.05, rng))
    res = run_joint(inp, JointParams(speed=SpeedUpdate(sigma_mps=0.05)),
                    frozenset({"imu", "gps", "speed"}))
    assert res.info["n_speed_updates"] == len(drive.truth)
    # 0.0288 measured: the speed and the GPS-borne velocity make the scale observable
    assert res.info["speed_scale"][-1] == pytest.approx(0.03, abs=0.0015)


def test_speed_holds_the_along_track_error_through_a_gps_outage(drive) -> None:
    """An accelerometer bias along the car's axis, which the filter does not estimate: over a
    20 s GPS outage the causal track runs away along-track without speed, not with it."""
    rng = np.random.default_rng(3)
    accel = np.array(drive.imu.accel_mps2)
    accel[:, 0] += 0.05
    biased = synth.Drive(drive.truth, ImuSamples(drive.imu.t_s, accel, drive.imu.gyro_radps),
                         drive.v_level_mps)
    out = (drive.truth.t_s >= 30.0) & (drive.truth.t_s < 50.0)
    gps = synth.noisy_gps(drive.truth, rng, 1.0, drop=out)
    speed = _speed(drive, 0.02, 0.05, rng)
    errs = {}
    for sensors in ({"imu", "gps"}, {"imu", "gps", "speed"}):
        inp = FusionInputs(drive.truth.t_s, synth.true_init(drive), synth.sigmas(gps_m=1.0),
                           imu=biased.imu, gps=gps, speed=speed)
        res = run_joint(inp, JointParams(), frozenset(sensors))
        p = res.info["T_level_imu_filtered"][:, :3, 3]
        errs["speed" in sensors] = float(np.sqrt(np.mean(np.sum(
            (p[out] - drive.truth.p_world_m[out])[:, :2] ** 2, axis=1))))
    # measured: 4.15 m without speed, 0.42 m with it
    assert errs[False] > 3.3
    assert errs[True] < 0.53
    assert errs[True] < 0.13 * errs[False]


def test_align_speed_puts_samples_on_the_nearest_frame() -> None:
    t = np.arange(5) * 0.1
    z = align_speed(t, SpeedSamples(np.array([0.01, 0.19, 0.38]), np.array([1.0, 2.0, 3.0])))
    np.testing.assert_array_equal(np.isnan(z), [False, True, False, True, False])
    assert list(z[[0, 2, 4]]) == [1.0, 2.0, 3.0]
    assert np.all(np.isnan(align_speed(t, None)))


def test_speed_needs_the_imu_and_the_joint_estimator(drive) -> None:
    rng = np.random.default_rng(4)
    inp = synth.inputs(drive, rng, vo=False)
    inp = FusionInputs(inp.t_s, inp.init, inp.sigmas, imu=inp.imu,
                       gps=GpsFixes(inp.gps.t_s, inp.gps.lla_deg_deg_m, inp.gps.p_enu_m),
                       speed=_speed(drive, 0.0, 0.05, rng))
    assert "speed" in inp.available()
    with pytest.raises(FusionError, match="use_speed needs use_imu"):
        run_joint(inp, JointParams(), frozenset({"gps", "speed"}))
    with pytest.raises(ConfigError, match="joint estimator only"):
        run_fusion(inp, "ekf", None, frozenset({"imu", "gps", "speed"}))
    with pytest.raises(ConfigError, match="fusion.joint.speed.sigma_mps: must be > 0"):
        JointParams(speed=SpeedUpdate(sigma_mps=0.0))
