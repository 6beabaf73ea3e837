"""The joint filter's composed settings (``fusion.joint.<part>.<key>``): composition, key
checks at compose time and in ``run_fusion``, the platform switch and what the state is
handed."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hydra.errors import ConfigCompositionException

from odofuse.errors import ConfigError
from odofuse.fusion import make_params
from odofuse.fusion.eskf import ATT, EskfState
from odofuse.fusion.joint import ImuNoise, JointParams, Nhc, VoUpdate, eskf_params
from odofuse.fusion.joint.prior import (
    KITTI_SYNCED_GYRO_DENSITY_RADPS_PER_SQRT_HZ,
    with_gyro_priors,
    with_imu_records,
)
from odofuse.pipeline.fusion_params import (
    fusion_params,
    imu_grade_settings,
    imu_record_settings,
    platform_settings,
)
from tests.pipeline.conftest import compose_plain


def test_nested_override_reaches_its_part(tmp_path: Path) -> None:
    """A ``fusion.joint.<part>.<key>`` override composes into that part and no other."""
    cfg = compose_plain(tmp_path, ["fusion.joint.nhc.enabled=false",
                                   "fusion.joint.gps.gate_prob=0.99"])
    s = fusion_params(cfg["fusion"]).settings
    assert isinstance(s, JointParams)
    assert s.nhc == Nhc(enabled=False) and s.gps.gate_prob == 0.99
    assert s.zupt == JointParams().zupt and s.imu == JointParams().imu


@pytest.mark.parametrize("key", ["fusion.joint.bogus=1", "fusion.joint.nhc.enabeld=false",
                                 "fusion.joint.nhc_lateral_sigma_mps=0.3"])
def test_misspelt_or_flat_key_fails_at_compose_time(tmp_path: Path, key: str) -> None:
    """A misspelt key, nested or not, and a key of the flat layout fail at compose time."""
    with pytest.raises(ConfigCompositionException) as err:
        compose_plain(tmp_path, [key])
    assert key.split("=")[0].rsplit(".", 1)[-1] in str(err.value.__cause__ or err.value)


def test_run_fusion_mapping_builds_parts_and_names_a_bad_key() -> None:
    """``run_fusion``'s mapping form builds the nested parts and names a misspelt key."""
    p = make_params("joint", {"nhc": {"enabled": False}, "bias_fault": {"window": 0}})
    assert p.nhc.enabled is False and p.bias_fault.window == 0
    with pytest.raises(ConfigError, match=r"fusion.joint.nhc.enabeld: unknown key"):
        make_params("joint", {"nhc": {"enabeld": False}})


def test_platform_other_than_car_turns_the_car_constraints_off() -> None:
    """On a MAV the NHC, ZUPT and mounting angles are off and the record says so."""
    params = fusion_params({"estimator": "joint", "joint": {}})
    car, rec_car = platform_settings(params, "car")
    mav, rec_mav = platform_settings(params, "mav")
    assert car.settings == JointParams()
    assert rec_car == {"platform": "car", "nhc": True, "zupt": True, "mounting_angles": True}
    s = mav.settings
    assert not s.nhc.enabled and not s.zupt.enabled
    assert s.nhc.init_mount_pitch_sigma_rad == 0.0 == s.nhc.init_mount_yaw_sigma_rad
    assert rec_mav == {"platform": "mav", "nhc": False, "zupt": False, "mounting_angles": False}


def test_vo_scale_state_only_where_a_sensor_measures_distance() -> None:
    """``vo.scale_sigma`` reaches the state of a model that fuses GPS or speed; vision+IMU
    keeps VO's scale (its state at zero)."""
    p = JointParams(vo=VoUpdate(scale_sigma=0.01, scale_rw_per_sqrt_s=1e-4))
    vi, vig = eskf_params(p, use_vo=True), eskf_params(p, use_vo=True, measures_distance=True)
    assert (vi.vo_scale_sigma, vi.vo_scale_rw_per_sqrt_s) == (0.0, 0.0)
    assert (vig.vo_scale_sigma, vig.vo_scale_rw_per_sqrt_s) == (0.01, 1e-4)
    with pytest.raises(ConfigError, match=r"vo\.scale_sigma"):
        VoUpdate(scale_sigma=-0.1)


def test_state_is_handed_the_gyro_figures_of_its_sensor_set() -> None:
    """With VO the state gets the VO part's gyro density and end weight; ``gyro_priors=imu``
    gives it the IMU part's."""
    p = JointParams(imu=ImuNoise(gyro_noise_density_radps_per_sqrt_hz=2e-4),
                    vo=VoUpdate(gyro_noise_density_radps_per_sqrt_hz=3e-3, gyro_end_weight=0.9))
    no_vo, vo = eskf_params(p, use_vo=False), eskf_params(p, use_vo=True)
    assert (no_vo.gyro_noise_density_radps_per_sqrt_hz, no_vo.gyro_end_weight) == (2e-4, 0.5)
    assert (vo.gyro_noise_density_radps_per_sqrt_hz, vo.gyro_end_weight) == (3e-3, 0.9)
    imu_grade = with_gyro_priors(JointParams(imu=p.imu, vo=VoUpdate(gyro_priors="imu")))
    assert eskf_params(imu_grade, use_vo=True).gyro_noise_density_radps_per_sqrt_hz == 2e-4
    assert vo.pos_rw_m_per_sqrt_s == JointParams().motion.pos_rw_m_per_sqrt_s


def test_the_yaw_gyro_noise_with_vo_enters_the_yaw_process_noise_only() -> None:
    """``vo.gyro_yaw_noise_density_radps_per_sqrt_hz``: the level-frame yaw takes it, roll and
    pitch keep ``vo.gyro_noise_density_radps_per_sqrt_hz``; without VO, and with
    ``gyro_priors=imu``, it is not used; a negative one names its key."""
    p = JointParams(vo=VoUpdate(gyro_noise_density_radps_per_sqrt_hz=1e-3,
                                gyro_yaw_noise_density_radps_per_sqrt_hz=4e-4))
    assert eskf_params(p, use_vo=True).gyro_yaw_noise_density_radps_per_sqrt_hz == 4e-4
    assert eskf_params(p, use_vo=False).gyro_yaw_noise_density_radps_per_sqrt_hz is None
    imu_grade = with_gyro_priors(dataclasses.replace(
        p, vo=dataclasses.replace(p.vo, gyro_priors="imu")))
    assert eskf_params(imu_grade, use_vo=True).gyro_yaw_noise_density_radps_per_sqrt_hz is None
    state = EskfState(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(17),
                      eskf_params(p, use_vo=True), use_vo=True)
    f, w = np.array([0.0, 0.0, 9.81]), np.zeros(3)
    state.propagate_imu(f, f, w, w, 0.1)
    np.testing.assert_allclose(np.diag(state.P)[ATT], [1e-7, 1e-7, 1.6e-8], rtol=1e-12)
    with pytest.raises(ConfigError, match="gyro_yaw_noise_density_radps_per_sqrt_hz"):
        VoUpdate(gyro_yaw_noise_density_radps_per_sqrt_hz=-1e-4)


def test_the_imu_grade_gives_the_gyros_yaw_bias_prior() -> None:
    """A dataset's IMU grade sets the joint filter's yaw bias prior where the run sets none
    (KITTI's OXTS RT3003: 2 deg/h); a figure the run sets, and a dataset without a grade,
    keep the settings; ``vo.gyro_priors=imu`` records the IMU's own figure."""
    params = fusion_params({"estimator": "joint", "joint": {}})
    oxts, rec = imu_grade_settings(params, "oxts_rt3003")
    yaw = oxts.settings.vo.init_gyro_yaw_bias_sigma_radps
    assert yaw == pytest.approx(np.radians(2.0) / 3600.0)
    assert rec == {"imu_grade": "oxts_rt3003", "gyro_yaw_bias_sigma_radps": yaw,
                   "source": "IMU grade oxts_rt3003"}
    tactical, _ = imu_grade_settings(params, "tactical_mems")
    assert tactical.settings.vo.init_gyro_yaw_bias_sigma_radps == pytest.approx(
        np.radians(np.hypot(36.0, 5.1)) / 3600.0)
    none, rec_none = imu_grade_settings(params, None)
    assert none.settings == JointParams()
    assert rec_none["gyro_yaw_bias_sigma_radps"] == JointParams().vo.init_gyro_bias_sigma_radps
    set_by_run = fusion_params({"estimator": "joint",
                                "joint": {"vo": {"init_gyro_yaw_bias_sigma_radps": 3e-4}}})
    kept, rec_kept = imu_grade_settings(set_by_run, "oxts_rt3003")
    assert kept.settings.vo.init_gyro_yaw_bias_sigma_radps == 3e-4
    assert rec_kept["source"] == "fusion.joint.vo.init_gyro_yaw_bias_sigma_radps"
    imu = fusion_params({"estimator": "joint", "joint": {"vo": {"gyro_priors": "imu"}}})
    _, rec_imu = imu_grade_settings(imu, "oxts_rt3003")
    assert rec_imu["gyro_yaw_bias_sigma_radps"] == JointParams().imu.init_gyro_bias_sigma_radps
    cascade = fusion_params({"estimator": "cascade", "cascade": {}})
    assert imu_grade_settings(cascade, "oxts_rt3003")[0] == cascade


def test_the_datasets_records_give_the_gyro_model_with_vo() -> None:
    """Decision 0035: with VO the gyro takes the end sample of interval-mean rates and the
    trapezoid of instantaneous ones, and the density the dataset states for its records;
    a figure the run sets is kept, and a dataset that says nothing gets the filter's own
    (KITTI's synced OXTS: the end sample and 0.001). Without VO nothing changes."""
    default = JointParams()
    vi = eskf_params(default, use_vo=True)
    assert (vi.gyro_end_weight, vi.gyro_noise_density_radps_per_sqrt_hz) == (
        1.0, KITTI_SYNCED_GYRO_DENSITY_RADPS_PER_SQRT_HZ)
    assert with_imu_records(default, None, None) == default
    assert with_imu_records(default, "interval_mean", None).vo.gyro_end_weight == 1.0
    synthetic = with_imu_records(default, "instantaneous", 5.8e-5)
    got = eskf_params(synthetic, use_vo=True)
    assert (got.gyro_end_weight, got.gyro_noise_density_radps_per_sqrt_hz) == (0.5, 5.8e-5)
    assert eskf_params(synthetic, use_vo=False) == eskf_params(default, use_vo=False)
    assert eskf_params(synthetic, use_vo=True, records_per_sample=4).gyro_end_weight == (
        pytest.approx(1.0 - 0.5 / 4))
    set_by_run = JointParams(vo=VoUpdate(gyro_end_weight=0.8,
                                         gyro_noise_density_radps_per_sqrt_hz=2e-3))
    assert with_imu_records(set_by_run, "instantaneous", 5.8e-5) == set_by_run
    with pytest.raises(ConfigError, match="imu_rates: 'sampled'"):
        with_imu_records(default, "sampled", None)
    with pytest.raises(ConfigError, match=r"vo\.gyro_end_weight"):
        VoUpdate(gyro_end_weight=-0.5)


def test_the_gyro_model_with_vo_is_recorded_with_its_source() -> None:
    """``imu_record_settings`` returns the settings and what ``metrics.json`` records
    (``info.gyro_with_vo``): each figure and where it came from."""
    params = fusion_params({"estimator": "joint", "joint": {}})
    synthetic, rec = imu_record_settings(params, "instantaneous", 5.8e-5)
    assert synthetic.settings.vo.gyro_end_weight == 0.5
    assert rec == {"imu_rates": "instantaneous", "gyro_end_weight": 0.5,
                   "end_weight_source": "imu_rates instantaneous",
                   "gyro_noise_density_radps_per_sqrt_hz": 5.8e-5,
                   "noise_density_source": "the dataset's gyro records"}
    kitti, rec_kitti = imu_record_settings(params, "interval_mean", None)
    assert eskf_params(kitti.settings, use_vo=True) == eskf_params(JointParams(), use_vo=True)
    assert rec_kitti["noise_density_source"] == "the filter's default (KITTI's synced OXTS)"
    assert rec_kitti["gyro_noise_density_radps_per_sqrt_hz"] == 0.001
    set_by_run = fusion_params({"estimator": "joint",
                                "joint": {"vo": {"gyro_end_weight": 1.0}}})
    _, rec_run = imu_record_settings(set_by_run, "instantaneous", 5.8e-5)
    assert (rec_run["gyro_end_weight"], rec_run["end_weight_source"]) == (
        1.0, "fusion.joint.vo.gyro_end_weight")
    imu = fusion_params({"estimator": "joint", "joint": {"vo": {"gyro_priors": "imu"}}})
    _, rec_imu = imu_record_settings(imu, "instantaneous", 5.8e-5)
    assert rec_imu["gyro_noise_density_radps_per_sqrt_hz"] == (
        JointParams().imu.gyro_noise_density_radps_per_sqrt_hz)
    cascade = fusion_params({"estimator": "cascade", "cascade": {}})
    assert imu_record_settings(cascade, "instantaneous", 5.8e-5) == (cascade, None)
