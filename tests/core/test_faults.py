"""Fault injection: windows, GPS outages and jumps, IMU bias/noise/jitter, validation, record."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from odofuse.core.faults import (
    FaultParams,
    GpsFaults,
    ImuFaults,
    VisionFaults,
    apply_gps_faults,
    apply_imu_faults,
    in_windows,
    vision_fault_frames,
)
from odofuse.core.types import GpsFixes, ImuSamples
from odofuse.errors import ConfigError


def _fixes(n: int = 400, t0_s: float = 100.0) -> GpsFixes:
    t = t0_s + np.arange(n) * 0.1
    lla = np.column_stack([np.full(n, 49.0), np.full(n, 8.4), np.full(n, 110.0)])
    enu = np.column_stack([np.arange(n) * 1.0, np.zeros(n), np.zeros(n)])
    return GpsFixes(t, lla, enu)


def _imu(n: int = 300) -> ImuSamples:
    t = 5.0 + np.arange(n) * 0.01
    return ImuSamples(t, np.tile([0.0, 0.0, 9.81], (n, 1)), np.zeros((n, 3)))


def test_in_windows_is_half_open() -> None:
    t = np.array([0.0, 1.0, 1.5, 2.0, 3.0])
    np.testing.assert_array_equal(in_windows(t, ((1.0, 2.0),)), [0, 1, 1, 0, 0])
    np.testing.assert_array_equal(in_windows(t, ((1.0, 2.0), (3.0, 4.0))), [0, 1, 1, 0, 1])
    assert not in_windows(t, ()).any()


def test_gps_outage_removes_exactly_the_window_relative_to_t0() -> None:
    fixes = _fixes()
    out, jumped = apply_gps_faults(fixes, GpsFaults(outages_s=((8.0, 28.0),)), 100.0,
                                   np.random.default_rng(0))
    rel = out.t_s - 100.0
    assert not ((rel >= 8.0 - 1e-9) & (rel < 28.0 - 1e-9)).any()
    assert len(out) == len(fixes) - 200
    assert not jumped.any()
    np.testing.assert_array_equal(out.p_enu_m, fixes.p_enu_m[~in_windows(fixes.t_s - 100.0,
                                                                         ((8.0, 28.0),))])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), fraction=st.floats(0.0, 1.0),
       jump_m=st.floats(0.5, 100.0))
def test_gps_jumps_have_the_chosen_size_and_rate(seed: int, fraction: float,
                                                 jump_m: float) -> None:
    fixes = _fixes(2000)
    out, jumped = apply_gps_faults(fixes, GpsFaults(jump_fraction=fraction, jump_m=jump_m),
                                   100.0, np.random.default_rng(seed))
    d = out.p_enu_m - fixes.p_enu_m
    horiz = np.linalg.norm(d[:, :2], axis=1)
    np.testing.assert_allclose(horiz[jumped], jump_m, rtol=1e-9)
    assert np.all(horiz[~jumped] == 0.0) and np.all(d[:, 2] == 0.0)
    assert jumped.sum() == round(fraction * len(fixes))
    again, jumped2 = apply_gps_faults(fixes, GpsFaults(jump_fraction=fraction, jump_m=jump_m),
                                      100.0, np.random.default_rng(seed))
    np.testing.assert_array_equal(again.p_enu_m, out.p_enu_m)
    np.testing.assert_array_equal(jumped2, jumped)


def test_imu_bias_step_noise_burst_and_jitter() -> None:
    imu = _imu()
    f = ImuFaults(bias_step_t_s=1.0, bias_step_accel_mps2=(0.2, -0.1, 0.0),
                  bias_step_gyro_radps=(0.0, 0.0, 0.005), noise_burst_s=((2.0, 2.5),),
                  timestamp_jitter_s=0.002)
    out = apply_imu_faults(imu, f, np.random.default_rng(3))
    rel = imu.t_s - imu.t_s[0]
    before = rel < 1.0
    np.testing.assert_array_equal(out.accel_mps2[before], imu.accel_mps2[before])
    quiet = (rel >= 1.0) & ~in_windows(rel, ((2.0, 2.5),))
    np.testing.assert_allclose(out.accel_mps2[quiet] - imu.accel_mps2[quiet],
                               np.tile([0.2, -0.1, 0.0], (quiet.sum(), 1)), atol=1e-12)
    np.testing.assert_allclose(out.gyro_radps[quiet][:, 2], 0.005, atol=1e-12)
    burst = in_windows(rel, ((2.0, 2.5),))
    noise = out.accel_mps2[burst] - imu.accel_mps2[burst] - np.array([0.2, -0.1, 0.0])
    assert 0.3 < noise.std() < 0.7
    assert np.all(np.diff(out.t_s) > 0), "jitter must keep timestamps increasing"
    assert 0 < np.abs(out.t_s - imu.t_s).max() <= 0.45 * 0.01 + 1e-12


def test_no_fault_is_identity() -> None:
    imu = _imu()
    out = apply_imu_faults(imu, ImuFaults(), np.random.default_rng(0))
    np.testing.assert_array_equal(out.accel_mps2, imu.accel_mps2)
    np.testing.assert_array_equal(out.t_s, imu.t_s)
    fixes = _fixes()
    g, j = apply_gps_faults(fixes, GpsFaults(), 100.0, np.random.default_rng(0))
    np.testing.assert_array_equal(g.p_enu_m, fixes.p_enu_m)
    assert not j.any()
    assert not FaultParams().active


def test_vision_fault_frames_relative_to_first_frame() -> None:
    t = 50.0 + np.arange(100) * 0.1
    mask = vision_fault_frames(t, VisionFaults(blackout_s=((1.0, 2.0),)))
    assert mask.sum() == 10 and mask[10] and not mask[20]


@pytest.mark.parametrize("make", [
    lambda: GpsFaults(outages_s=((5.0, 5.0),)),
    lambda: GpsFaults(outages_s=((float("nan"), 5.0),)),
    lambda: GpsFaults(jump_fraction=1.5),
    lambda: GpsFaults(jump_m=-1.0),
    lambda: VisionFaults(mode="fog"),
    lambda: VisionFaults(on_bad_frame="ignore"),
    lambda: ImuFaults(timestamp_jitter_s=-0.1),
    lambda: ImuFaults(noise_burst_s=((3.0, 1.0),)),
])
def test_bad_fault_config_is_a_config_error_naming_the_key(make) -> None:
    with pytest.raises(ConfigError, match="faults\\."):
        make()


def test_record_is_json_and_combines_blocks() -> None:
    f = FaultParams(name="combo", gps=GpsFaults(outages_s=((8, 28),), jump_fraction=0.05),
                    vision=VisionFaults(blackout_s=((5, 8),)),
                    imu=ImuFaults(bias_step_t_s=10.0))
    doc = json.loads(json.dumps(f.record()))
    assert doc["gps"]["outages_s"] == [[8.0, 28.0]] and doc["gps"]["jump_fraction"] == 0.05
    assert doc["vision"]["blackout_s"] == [[5.0, 8.0]] and doc["imu"]["bias_step_t_s"] == 10.0
    assert doc["active"] is True and doc["name"] == "combo"
    assert f.windows() == {"gps": ((8.0, 28.0),), "vision": ((5.0, 8.0),), "imu": (),
                           "imu_bias": ((10.0, 20.0),)}
    assert "imu_bias" not in FaultParams().windows()
