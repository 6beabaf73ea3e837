"""Thesis cascades: stage membership, differential test, intermediate outputs, determinism."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from odofuse.core.geometry import chain_relative
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import CascadeParams, Stage, pf, run_cascade, run_fusion
from tests.conftest import skip_or_fail
from tests.fusion import synth
from tests.fusion.drive0020 import rmse_2d_m


@pytest.fixture(scope="module")
def drive() -> synth.Drive:
    return synth.circle_drive(n=150)


@pytest.fixture(scope="module")
def inputs(drive):
    return synth.inputs(drive, np.random.default_rng(0), vo_sigma_m=0.02, vo_sigma_rad=0.002)


def _small(n: int = 200, **kw) -> CascadeParams:
    return CascadeParams(position_stages=(Stage("imu", "vision", n), Stage("fused", "gps", n)),
                         orientation_stages=(Stage("vision", "imu", n),), **kw)


def test_imu_vision_has_no_gps_stage(inputs) -> None:
    res = run_cascade(inputs, _small(), frozenset({"imu", "vision"}), np.random.default_rng(0))
    labels = [s["stage"] for s in res.info["position_stage_outputs"]]
    assert labels == ["imu->vision"]
    assert res.info["dropped_stages"] == ["position:fused->gps"]
    assert res.info["orientation_source"] == "cascade"


def test_full_cascade_returns_intermediate_stage(inputs, drive) -> None:
    res = run_cascade(inputs, _small(), frozenset({"imu", "vision", "gps"}),
                      np.random.default_rng(0))
    outs = res.info["position_stage_outputs"]
    assert [s["stage"] for s in outs] == ["imu->vision", "fused->gps"]
    vis_imu = outs[0]["track"]
    assert vis_imu.shape == (len(drive.truth), 3)
    np.testing.assert_array_equal(outs[1]["track"], res.trajectory.p_world_m)
    assert res.trajectory.world == "level" and res.trajectory.body == "imu"
    assert res.spread_m.shape == (len(drive.truth),) and np.all(res.spread_m > 0)
    # fused position better than the drifting IMU track it was predicted from
    err_imu = rmse_2d_m(inputs.imu_track.p_world_m, drive.truth.p_world_m)
    assert rmse_2d_m(vis_imu, drive.truth.p_world_m) < err_imu


def test_fused_stage_process_noise_is_the_predictors_by_default(inputs) -> None:
    sensors = frozenset({"imu", "vision", "gps"})
    outs = {}
    for mode in ("predictor", "combined"):
        params = _small(fused_sigma=mode)
        res = run_cascade(inputs, params, sensors, np.random.default_rng(0))
        outs[mode] = res.info["position_stage_outputs"]
    s_imu = inputs.sigma("imu").position_m
    s_vis = inputs.sigma("vision").position_m
    assert outs["predictor"][1]["predict_sigma"] == pytest.approx(s_imu)
    assert outs["combined"][1]["predict_sigma"] == pytest.approx(
        1.0 / np.sqrt(1.0 / s_imu**2 + 1.0 / s_vis**2))


def test_imu_gps_predicts_gps_stage_with_imu(inputs, drive) -> None:
    res = run_cascade(inputs, _small(), frozenset({"imu", "gps"}), np.random.default_rng(0))
    assert [s["stage"] for s in res.info["position_stage_outputs"]] == ["fused->gps"]
    assert res.info["orientation_source"] == "imu"
    err = rmse_2d_m(res.trajectory.p_world_m, drive.truth.p_world_m)
    assert err < 0.29 * rmse_2d_m(inputs.imu_track.p_world_m, drive.truth.p_world_m)  # 0.229


def test_one_particle_zero_noise_equals_dead_reckoning(inputs) -> None:
    one = Stage("imu", "vision", particles=1, predict_sigma=0.0, init_spread=0.0)
    rot = Stage("vision", "imu", particles=1, predict_sigma=0.0, init_spread=0.0)
    res = run_cascade(inputs, CascadeParams((one,), (rot,)), frozenset({"imu", "vision"}),
                      np.random.default_rng(0))
    expected = inputs.imu_track.p_world_m - inputs.imu_track.p_world_m[0] + np.asarray(
        inputs.init.p_level_m)
    np.testing.assert_allclose(res.trajectory.p_world_m, expected, atol=1e-9)
    # the one orientation particle follows the VO-chained attitude exactly
    R_vo = chain_relative(inputs.vo_T_imuprev_imucurr(), inputs.T_level_imu0())[:, :3, :3]
    np.testing.assert_allclose(res.trajectory.R_world_body, R_vo, atol=1e-9)


def test_same_seed_same_result(inputs) -> None:
    a = run_cascade(inputs, _small(100), None, np.random.default_rng(5))
    b = run_cascade(inputs, _small(100), None, np.random.default_rng(5))
    np.testing.assert_array_equal(a.trajectory.T_world_body, b.trajectory.T_world_body)
    c = run_cascade(inputs, _small(100), None, np.random.default_rng(6))
    assert not np.array_equal(a.trajectory.T_world_body, c.trajectory.T_world_body)


@pytest.mark.parametrize(("scheme", "thr"), [("systematic", 1.0), ("stratified", 0.5)])
def test_numba_and_numpy_give_the_same_cascade(inputs, scheme, thr) -> None:
    """The particle filter's compiled kernels change no bit of a cascade's output."""
    if importlib.util.find_spec("numba") is None:
        skip_or_fail("numba not installed (pip install odofuse[fast])")
    out = {}
    for name in ("numpy", "numba"):
        previous = pf.set_backend(name)
        try:
            out[name] = run_cascade(inputs, _small(300, resampling=scheme, ess_threshold=thr),
                                    None, np.random.default_rng(5))
        finally:
            pf.set_backend(previous)
    np.testing.assert_array_equal(out["numba"].trajectory.T_world_body,
                                  out["numpy"].trajectory.T_world_body)
    np.testing.assert_array_equal(out["numba"].spread_m, out["numpy"].spread_m)


@pytest.mark.parametrize("scheme", ["systematic", "stratified", "residual", "multinomial"])
def test_every_resampler_runs(inputs, scheme) -> None:
    res = run_cascade(inputs, _small(100, resampling=scheme, ess_threshold=0.5), None,
                      np.random.default_rng(0))
    assert np.all(np.isfinite(res.trajectory.T_world_body))


def test_orientation_cascade_uses_so3(inputs, drive) -> None:
    res = run_cascade(inputs, _small(), frozenset({"imu", "vision"}), np.random.default_rng(0))
    from odofuse.core.geometry import angle_between_rotations

    err = angle_between_rotations(res.trajectory.R_world_body, drive.truth.R_world_body)
    assert err.max() < 0.0085  # 0.0068 rad


def test_gps_gaps_skip_updates(drive) -> None:
    rng = np.random.default_rng(0)
    drop = (drive.truth.t_s > 5) & (drive.truth.t_s < 8)
    gps = synth.noisy_gps(drive.truth, rng, 1.5, drop=drop)
    inp = synth.inputs(drive, rng, gps=gps)
    res = run_cascade(inp, _small(), frozenset({"imu", "gps"}), np.random.default_rng(0))
    n_fixes = int((~drop).sum())
    assert res.info["position_stage_outputs"][0]["n_resampled"] == n_fixes


def test_config_errors(inputs) -> None:
    with pytest.raises(ConfigError, match="predict"):
        Stage("gps", "vision")
    with pytest.raises(ConfigError, match="GPS has no orientation"):
        CascadeParams(orientation_stages=(Stage("vision", "gps"),))
    with pytest.raises(ConfigError, match="resampling"):
        CascadeParams(resampling="bogus")
    with pytest.raises(ConfigError, match="fused_sigma"):
        CascadeParams(fused_sigma="bogus")
    with pytest.raises(FusionError, match="Generator"):
        run_cascade(inputs, _small(), None, None)
    params = run_fusion(inputs, "cascade", {"position_stages": [
        {"predict": "imu", "update": "gps", "particles": 50}], "orientation_stages": []},
        {"imu", "gps"}, np.random.default_rng(0))
    assert [s["stage"] for s in params.info["position_stage_outputs"]] == ["imu->gps"]
