"""Bad samples of a stream (non-finite, repeated or reversed times) and gaps between samples."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.sample_checks import (
    NONFINITE,
    OUT_OF_ORDER,
    check_samples,
    sample_fault,
    time_gaps,
)


def test_check_samples_marks_nans_repeats_and_reversals() -> None:
    t = np.array([0.0, 0.1, 0.2, 0.2, 0.15, 0.3, np.nan, 0.4, 0.5, 0.6])
    f = np.zeros((10, 3))
    f[5, 1] = np.nan  # a NaN value
    f[8, 2] = np.inf
    check = check_samples(t, {"accel_mps2": f, "gyro_radps": np.zeros((10, 3))})
    np.testing.assert_array_equal(np.flatnonzero(check.nonfinite), [5, 6, 8])
    np.testing.assert_array_equal(np.flatnonzero(check.out_of_order), [3, 4])
    assert check.n_bad == 5 and check.first_bad() == 3
    assert check.counts() == {NONFINITE: 3, OUT_OF_ORDER: 2}
    kept = t[check.ok]
    np.testing.assert_array_equal(kept, [0.0, 0.1, 0.2, 0.4, 0.6])
    msg = check.describe("oxts")
    assert msg.startswith("oxts: 5 of 10 samples bad")
    assert "3 non-finite, first at index 5, t = 0.3 s" in msg
    assert "2 out of order, first at index 3, t = 0.2 s" in msg


def test_samples_after_a_reversal_are_judged_against_the_last_kept_time() -> None:
    """A clock that jumps back and climbs again: its samples are out of order until they
    pass the last kept time (the causal rule), then kept."""
    t = np.array([0.0, 1.0, 2.0, 0.5, 1.5, 2.0, 2.5, 3.0])
    check = check_samples(t)
    np.testing.assert_array_equal(check.ok, [1, 1, 1, 0, 0, 0, 1, 1])
    assert not check.nonfinite.any()
    assert check_samples(np.arange(5.0)).describe("imu") == "imu: all 5 samples good"


def test_check_samples_is_the_one_sample_rule_applied_in_turn() -> None:
    """``check_samples`` over a stream keeps exactly the samples that ``sample_fault``,
    fed the stream one sample at a time, lets through."""
    rng = np.random.default_rng(7)
    n = 400
    t = np.cumsum(rng.uniform(0.05, 0.15, n))
    t[rng.choice(n, 30, replace=False)] -= rng.uniform(0.0, 1.0, 30)  # reversals
    t[rng.choice(n, 10, replace=False)] = np.nan
    rep = rng.choice(np.arange(1, n), 10, replace=False)
    t[rep] = t[rep - 1]  # repeats (some of a NaN or of a reversal)
    v = rng.normal(size=(n, 3))
    v[rng.choice(n, 10, replace=False), rng.integers(0, 3, 10)] = np.nan
    check = check_samples(t, {"v": v})
    t_last, reasons = None, []
    for k in range(n):
        fault = sample_fault(t[k], {"v": v[k]}, t_last)
        reasons.append(None if fault is None else fault[0])
        if fault is None:
            t_last = t[k]
    np.testing.assert_array_equal(check.nonfinite, [r == NONFINITE for r in reasons])
    np.testing.assert_array_equal(check.out_of_order, [r == OUT_OF_ORDER for r in reasons])
    assert check.out_of_order.sum() > 20 and check.nonfinite.sum() >= 15
    assert np.all(np.diff(t[check.ok]) > 0)


def test_sample_fault_names_what_is_wrong() -> None:
    assert sample_fault(1.0, {"a": np.zeros(3)}, 0.5) is None
    assert sample_fault(0.0, {}, None) is None
    reason, detail = sample_fault(1.0, {"a": np.zeros(3), "gyro_radps": [0.0, np.nan, 0.0]}, 0.5)
    assert reason == NONFINITE and detail.startswith("gyro_radps = [")
    assert "nan" in detail
    assert sample_fault(np.inf, {}, None) == (NONFINITE, "time t_s = inf")
    reason, detail = sample_fault(0.5, {}, 0.5)
    assert reason == OUT_OF_ORDER and "a repeat" in detail and "not after" in detail
    reason, detail = sample_fault(0.4, {}, 0.5)
    assert reason == OUT_OF_ORDER and "a reversal" in detail


def test_check_samples_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError, match="t_s must be"):
        check_samples(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="accel_mps2 has 2 rows"):
        check_samples(np.arange(3.0), {"accel_mps2": np.zeros((2, 3))})
    assert check_samples(np.zeros(0)).n_bad == 0


def test_time_gaps() -> None:
    t = np.array([0.0, 0.1, 0.2, 0.8, 0.9, 3600.9, 3601.0])
    np.testing.assert_array_equal(time_gaps(t, 0.5), [3, 5])
    np.testing.assert_array_equal(time_gaps(t, 0.7), [5])
    assert len(time_gaps(t[:3], 0.5)) == 0
