"""The online API (odofuse.online) equals the batch joint filter's causal track."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.imu import ImuBias
from odofuse.core.types import GpsFixes, StereoCalib
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import JointParams, align_gps, run_joint
from odofuse.fusion.joint import GpsUpdate, ImuNoise, initial_alignment
from odofuse.fusion.joint.prior import with_imu_grade, with_imu_records
from odofuse.online import OnlineFusion
from tests.fusion import synth
from tests.fusion.drive0020 import drive0020_inputs


def _online_track(inputs, sensors, params=None, imu_grade=None, **records) -> np.ndarray:
    """Feed ``inputs`` frame by frame (GPS fix, IMU sample, then VO) to OnlineFusion, from
    the initial state the batch run starts from (:func:`initial_alignment`: with VO and a
    ``vo.align_window_s``, its roll and pitch read the first frames, which an online run has
    not seen yet)."""
    init = initial_alignment(inputs, params or JointParams(), frozenset(sensors)).init
    calib = None
    if "vision" in sensors:
        calib = StereoCalib(np.eye(3) * 700.0 + np.diag([0, 0, -699.0]), 0.54, (100, 100),
                            inputs.T_cam0_imu)
    online = OnlineFusion(init, inputs.sigmas, params, sensors, calib=calib,
                          imu_bias=inputs.imu_bias, imu_grade=imu_grade, **records)
    z = align_gps(inputs.t_s, inputs.gps) if "gps" in sensors else None
    out = []
    for k, t in enumerate(inputs.t_s):
        if z is not None and np.all(np.isfinite(z[k])):
            online.add_gps(t, z[k])
        ep = online.add_imu(t, inputs.imu.accel_mps2[k], inputs.imu.gyro_radps[k])
        if "vision" in sensors:
            assert ep is None
            T = None if k == 0 or inputs.vo_failed[k - 1] else inputs.vo_T_prev_curr[k - 1]
            ep = online.add_vo(t, T)
        assert not ep.imu_gap and ep.imu_gap_s == 0.0  # clean input: no interval bridged
        assert ep.spread_m == np.sqrt(np.trace(ep.cov_pos_m2))
        assert (ep.T_level_imu_track is None) == ("gps" in sensors)
        out.append(ep.T_level_imu if ep.T_level_imu_track is None else ep.T_level_imu_track)
    assert not online.skipped
    return np.array(out)


@pytest.mark.parametrize("sensors", [{"imu", "gps"}, {"vision", "imu", "gps"},
                                     {"vision", "imu"}])
def test_online_equals_batch_causal_synthetic(sensors) -> None:
    drive = synth.circle_drive(n=200)
    inputs = synth.inputs(drive, np.random.default_rng(3), vo_sigma_m=0.02, vo_sigma_rad=0.002)
    # a few 20 m GPS jumps so that the gate (and its recovery) takes part
    p = inputs.gps.p_enu_m.copy()
    p[60:75] += 20.0
    inputs = dataclasses.replace(inputs, gps=GpsFixes(inputs.gps.t_s, inputs.gps.lla_deg_deg_m,
                                                      p))
    batch = run_joint(inputs, JointParams(), frozenset(sensors))
    if "gps" in sensors:
        assert batch.n_gps_rejected > 0
    online = _online_track(inputs, sensors)
    np.testing.assert_allclose(online, batch.info["T_level_imu_filtered"], atol=1e-9, rtol=0)


def test_online_starts_from_the_imu_biases_as_batch() -> None:
    """A biased IMU with its biases given (``imu_bias``, as a rest at the start measures
    them): the online track equals the batch one, and both start from those biases."""
    drive = synth.circle_drive(n=150)
    inputs = synth.inputs(drive, np.random.default_rng(4))
    bias = ImuBias(np.array([0.02, -0.01, 0.03]), np.array([2e-4, -1e-4, 3e-4]), rest_s=3.0,
                   accel_sigma_mps2=0.003, gyro_sigma_radps=5e-5)
    imu = dataclasses.replace(inputs.imu, accel_mps2=inputs.imu.accel_mps2 + bias.accel_mps2,
                              gyro_radps=inputs.imu.gyro_radps + bias.gyro_radps)
    inputs = dataclasses.replace(inputs, imu=imu, imu_bias=bias)
    sensors = {"imu", "gps"}
    batch = run_joint(inputs, JointParams(), frozenset(sensors))
    online = _online_track(inputs, sensors)
    np.testing.assert_allclose(online, batch.info["T_level_imu_filtered"], atol=1e-9, rtol=0)
    np.testing.assert_allclose(batch.info["gyro_bias_radps"][0], bias.gyro_radps, atol=1e-5)


def test_online_takes_the_gyros_yaw_bias_prior_from_the_imu_grade() -> None:
    """``imu_grade`` gives the online filter the yaw bias prior the batch run takes from
    ``Sequence.imu_grade``: the tracks are equal, and differ from those without a grade
    where VO drifts; an unknown grade names the argument."""
    drive = synth.circle_drive(n=150)
    inputs = dataclasses.replace(
        synth.inputs(drive, np.random.default_rng(5), vo_sigma_m=0.01, vo_sigma_rad=1e-3),
        vo_T_prev_curr=synth.drifting_vo(drive.truth, 1e-4))
    sensors = {"vision", "imu"}
    graded = with_imu_grade(JointParams(), "oxts_rt3003")
    batch = run_joint(inputs, graded, frozenset(sensors))
    online = _online_track(inputs, sensors, imu_grade="oxts_rt3003")
    np.testing.assert_allclose(online, batch.info["T_level_imu_filtered"], atol=1e-9, rtol=0)
    plain = run_joint(inputs, JointParams(), frozenset(sensors))
    assert not np.allclose(plain.info["T_level_imu_filtered"][-1], online[-1], atol=1e-4)
    init = synth.true_init(drive)
    with pytest.raises(ConfigError, match="imu_grade: 'navigation'"):
        OnlineFusion(init, inputs.sigmas, sensors={"imu", "gps"}, imu_grade="navigation")


def test_online_takes_the_gyro_model_from_the_imus_records() -> None:
    """``imu_rates`` and ``imu_gyro_noise_density_radps_per_sqrt_hz`` give the online filter
    the gyro model with VO that the batch run takes from the Sequence (decision 0035): the
    tracks are equal, and differ from those of the filter's own figures; an unknown kind
    of rate names the argument."""
    drive = synth.circle_drive(n=150)
    inputs = synth.inputs(drive, np.random.default_rng(6), vo_sigma_m=0.01, vo_sigma_rad=1e-3)
    sensors = {"vision", "imu"}
    records = {"imu_rates": "instantaneous", "imu_gyro_noise_density_radps_per_sqrt_hz": 1e-4}
    stated = with_imu_records(JointParams(), *records.values())
    batch = run_joint(inputs, stated, frozenset(sensors))
    online = _online_track(inputs, sensors, **records)
    np.testing.assert_allclose(online, batch.info["T_level_imu_filtered"], atol=1e-9, rtol=0)
    plain = run_joint(inputs, JointParams(), frozenset(sensors))
    assert not np.allclose(plain.info["T_level_imu_filtered"][-1], online[-1], atol=1e-6)
    with pytest.raises(ConfigError, match="imu_rates: 'sampled'"):
        OnlineFusion(synth.true_init(drive), inputs.sigmas, sensors=sensors,
                     imu_rates="sampled")


@pytest.mark.kitti
def test_online_equals_batch_causal_drive0020(kitti_root) -> None:
    inputs, _ = drive0020_inputs(kitti_root, seed=0, outages_s=((40.0, 60.0),))
    trust = JointParams(imu=ImuNoise(skip_gapfilled=False), gps=GpsUpdate(skip_gapfilled=False))
    batch = run_joint(inputs, trust, frozenset({"imu", "gps"}))
    online = _online_track(inputs, {"imu", "gps"}, trust)
    np.testing.assert_allclose(online, batch.info["T_level_imu_filtered"], atol=1e-9, rtol=0)


def test_online_rejects_bad_input() -> None:
    drive = synth.circle_drive(n=10)
    inputs = synth.inputs(drive, np.random.default_rng(0))
    online = OnlineFusion(inputs.init, inputs.sigmas)
    with pytest.raises(FusionError, match="add_imu"):
        online.add_imu(0.0, np.zeros(2), np.zeros(3))
    online.add_imu(0.0, drive.imu.accel_mps2[0], drive.imu.gyro_radps[0])
    with pytest.raises(FusionError, match="not after"):
        online.add_imu(0.0, drive.imu.accel_mps2[0], drive.imu.gyro_radps[0])
    with pytest.raises(FusionError, match="vision"):
        OnlineFusion(inputs.init, inputs.sigmas, sensors={"vision", "imu"})
    with pytest.raises(FusionError, match="unknown"):
        OnlineFusion(inputs.init, inputs.sigmas, sensors={"lidar"})


def test_add_stereo_runs_the_pipeline_default_vo(tmp_path) -> None:
    """Stereo pairs fed to :meth:`OnlineFusion.add_stereo` (no VO settings given) give the
    track of the same filter fed the batch VO of the pipeline's default, ``vo=klt_f2f``
    with ``depth=ncc_sub``, one pair at a time."""
    from odofuse.data.loaders import load_synthetic
    from odofuse.pipeline.presets import vision_preset
    from odofuse.vision.vo import run_vo
    from tests.data.conftest import TINY, TINY_SEED

    seq = load_synthetic(tmp_path, TINY, TINY_SEED)
    frames, calib = seq.require_frames(), seq.require_calib()
    vo = run_vo(frames, calib, *vision_preset("klt_f2f"))
    assert vo.n_failed < len(vo)
    inputs = synth.inputs(synth.circle_drive(n=len(frames)), np.random.default_rng(1))
    stereo, given = (OnlineFusion(inputs.init, inputs.sigmas, sensors={"vision", "imu"},
                                  calib=calib) for _ in range(2))
    for k, t in enumerate(inputs.t_s):
        for online in (stereo, given):
            online.add_imu(t, inputs.imu.accel_mps2[k], inputs.imu.gyro_radps[k])
        a = stereo.add_stereo(t, *frames.pair(k))
        b = given.add_vo(t, None if k == 0 or vo.failed[k - 1] else vo.T_prev_curr[k - 1])
        np.testing.assert_array_equal(a.T_level_imu, b.T_level_imu)
