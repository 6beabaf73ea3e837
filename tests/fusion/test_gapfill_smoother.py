"""Gap-filled inertial records, the RTS smoother and the initial position prior."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.types import GpsFixes, ImuSamples
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.inputs import FusionInputs, gapfilled_imu_samples
from odofuse.fusion.joint import ImuNoise, Smoother, VoUpdate
from tests.fusion import synth
from tests.fusion.drive0020 import drive0020_inputs, rmse_2d_m

IMU_GPS = frozenset({"imu", "gps"})


@pytest.fixture(scope="module")
def drive() -> synth.Drive:
    return synth.circle_drive(n=200)


def _gapfill(imu: ImuSamples, lo: int, hi: int, accel_end: np.ndarray, gyro_end: np.ndarray
             ) -> ImuSamples:
    """Samples lo..hi replaced by a linear ramp from sample lo to wrong values at hi."""
    a, w = imu.accel_mps2.copy(), imu.gyro_radps.copy()
    s = np.linspace(0.0, 1.0, hi - lo + 1)[:, None]
    a[lo:hi + 1] = (1 - s) * a[lo] + s * accel_end
    w[lo:hi + 1] = (1 - s) * w[lo] + s * gyro_end
    return ImuSamples(imu.t_s, a, w)


def _noisy(imu: ImuSamples, rng: np.random.Generator) -> ImuSamples:
    return ImuSamples(imu.t_s, imu.accel_mps2 + 0.01 * rng.standard_normal(imu.accel_mps2.shape),
                      imu.gyro_radps + 1e-4 * rng.standard_normal(imu.gyro_radps.shape))


def test_gapfill_detection(drive) -> None:
    rng = np.random.default_rng(0)
    noisy = _noisy(drive.imu, rng)
    assert not gapfilled_imu_samples(noisy).any()
    # exact constant readings (a noise-free simulator cruising) are not a gap fill
    assert not gapfilled_imu_samples(drive.imu).any()
    filled = _gapfill(noisy, 20, 32, np.array([0.5, 2.0, 9.7]), np.array([0.0, 0.0, 0.3]))
    np.testing.assert_array_equal(np.nonzero(gapfilled_imu_samples(filled))[0],
                                  np.arange(20, 33))
    short = _gapfill(noisy, 50, 52, np.array([0.5, 2.0, 9.7]), np.array([0.0, 0.0, 0.3]))
    assert not gapfilled_imu_samples(short).any()  # one interior collinear sample only


def test_gapfilled_imu_is_not_trusted(drive) -> None:
    rng = np.random.default_rng(1)
    inp = synth.inputs(drive, rng, vo_sigma_m=0.01, vo_sigma_rad=0.001)
    bad = _gapfill(_noisy(drive.imu, rng), 0, 12, np.array([0.0, 3.0, 9.81]),
                   np.array([0.0, 0.0, 0.5]))
    inp = FusionInputs(inp.t_s, inp.init, inp.sigmas, imu=bad, vo_T_prev_curr=inp.vo_T_prev_curr,
                       vo_failed=inp.vo_failed, T_cam0_imu=inp.T_cam0_imu, gps=inp.gps)
    vi = frozenset({"imu", "vision"})
    skip = run_joint(inp, JointParams(), vi)
    trust = run_joint(inp, JointParams(imu=ImuNoise(skip_gapfilled=False)), vi)
    truth = drive.truth.p_world_m
    assert skip.info["imu_gapfilled"][:13].all() and not skip.info["imu_gapfilled"][13:].any()
    e_skip = rmse_2d_m(skip.trajectory.p_world_m, truth)
    e_trust = rmse_2d_m(trust.trajectory.p_world_m, truth)
    assert e_skip < 0.088 * e_trust  # 0.070


def test_flagged_filled_samples_are_not_trusted(drive) -> None:
    # held wrong readings (constant: the detector cannot see them) flagged by the logger
    rng = np.random.default_rng(1)
    inp = synth.inputs(drive, rng, vo_sigma_m=0.01, vo_sigma_rad=0.001)
    noisy = _noisy(drive.imu, rng)
    a, w = noisy.accel_mps2.copy(), noisy.gyro_radps.copy()
    a[:13], w[:13] = [0.0, 3.0, 9.81], [0.0, 0.0, 0.5]
    held = ImuSamples(noisy.t_s, a, w)
    assert not gapfilled_imu_samples(held)[:12].any()
    flags = np.arange(len(held)) < 13
    kw = dict(imu=held, vo_T_prev_curr=inp.vo_T_prev_curr, vo_failed=inp.vo_failed,
              T_cam0_imu=inp.T_cam0_imu, gps=inp.gps)
    vi = frozenset({"imu", "vision"})
    flagged = run_joint(FusionInputs(inp.t_s, inp.init, inp.sigmas, imu_filled=flags, **kw),
                        JointParams(), vi)
    unflagged = run_joint(FusionInputs(inp.t_s, inp.init, inp.sigmas, **kw), JointParams(), vi)
    np.testing.assert_array_equal(flagged.info["imu_gapfilled"], flags)
    truth = drive.truth.p_world_m
    assert rmse_2d_m(flagged.trajectory.p_world_m, truth) < 0.045 * rmse_2d_m(  # 0.036
        unflagged.trajectory.p_world_m, truth)
    with pytest.raises(Exception, match="imu_filled"):
        FusionInputs(inp.t_s, inp.init, inp.sigmas, imu_filled=flags[:-1], **kw)


def test_smoother_beats_filter_with_gps(drive) -> None:
    inp = synth.inputs(drive, np.random.default_rng(2), vo=False, gps_sigma_m=1.5)
    smooth = run_joint(inp, JointParams(), IMU_GPS)
    filt = run_joint(inp, JointParams(smoother=Smoother(enabled=False)), IMU_GPS)
    truth = drive.truth.p_world_m
    assert smooth.info["smoothed"] and not filt.info["smoothed"]
    np.testing.assert_allclose(smooth.info["T_level_imu_filtered"], filt.trajectory.T_world_body)
    assert rmse_2d_m(smooth.trajectory.p_world_m, truth) < 0.39 * rmse_2d_m(  # 0.310
        filt.trajectory.p_world_m, truth)
    # the last frame has no future: smoothed = filtered there
    np.testing.assert_allclose(smooth.trajectory.T_world_body[-1], filt.trajectory.T_world_body[-1])


def test_smoother_with_vo_clones_keeps_exact_inputs_exact(drive) -> None:
    inp = synth.inputs(drive, np.random.default_rng(0), vo_sigma_m=0.0, vo_sigma_rad=0.0,
                       gps_sigma_m=0.05)
    gps = GpsFixes(drive.truth.t_s, np.zeros((len(drive.truth), 3)), drive.truth.p_world_m)
    inp = FusionInputs(inp.t_s, inp.init, inp.sigmas, imu=inp.imu,
                       vo_T_prev_curr=inp.vo_T_prev_curr, vo_failed=inp.vo_failed,
                       T_cam0_imu=inp.T_cam0_imu, gps=gps)
    # from the exact initial state (the VO alignment is an estimate: test_vo_alignment.py)
    params = JointParams(vo=VoUpdate(align_window_s=0.0))
    res = run_joint(inp, params, frozenset({"imu", "vision", "gps"}))
    assert res.info["smoothed"]
    err = np.linalg.norm(res.trajectory.p_world_m - drive.truth.p_world_m, axis=1)
    assert err.max() < 4.4e-7  # 3.5e-7 m


def test_tight_gps_with_offset_init_is_not_gated_out(drive) -> None:
    rng = np.random.default_rng(3)
    inp = synth.inputs(drive, rng, vo=False, gps_sigma_m=0.02)
    init = synth.true_init(drive)
    off = type(init)(init.p_level_m + np.array([0.6, -0.4, 0.0]), init.v_level_mps,
                     init.R_level_imu, init.source, init.detail)
    inp = FusionInputs(inp.t_s, off, inp.sigmas, imu=inp.imu, gps=inp.gps)
    res = run_joint(inp, JointParams(), IMU_GPS)
    assert res.n_gps_rejected == 0
    assert rmse_2d_m(res.trajectory.p_world_m[5:], drive.truth.p_world_m[5:]) < 0.022  # 0.017


@pytest.mark.kitti
def test_drive0020_first_records_are_gapfilled(kitti_root) -> None:
    inputs, _ = drive0020_inputs(kitti_root, seed=0)
    flagged = np.nonzero(gapfilled_imu_samples(inputs.imu))[0]
    np.testing.assert_array_equal(flagged, np.arange(13))  # OXTS records 0-12
