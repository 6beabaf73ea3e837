"""Effective frames of a correlated error series and the NEES bounds of a consistent filter."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.consistency import nees
from odofuse.core.consistency_support import (
    all_inside_probability,
    consistent_nees_interval,
    effective_frames,
    lag1_correlation,
    nees_verdict,
    whitened_errors,
)


def _random_spd(rng: np.random.Generator, n: int) -> np.ndarray:
    A = rng.standard_normal((n, 3, 3)) * rng.uniform(0.05, 2.0, (n, 1, 1))
    return A @ np.swapaxes(A, -1, -2) + 1e-3 * np.eye(3)


def _ar1_errors(rng: np.random.Generator, C: np.ndarray, rho: float) -> np.ndarray:
    """Errors whose whitened series is a unit Gaussian AR(1) with correlation ``rho``."""
    u = np.zeros((len(C), 3))
    u[0] = rng.standard_normal(3)
    for k in range(1, len(C)):
        u[k] = rho * u[k - 1] + np.sqrt(1.0 - rho**2) * rng.standard_normal(3)
    return np.einsum("nij,nj->ni", np.linalg.cholesky(C), u)


@pytest.mark.parametrize("seed", range(4))
def test_whitening_undoes_the_covariance(seed: int) -> None:
    rng = np.random.default_rng(seed)
    C = _random_spd(rng, 40)
    e = _ar1_errors(rng, C, 0.0)
    u = whitened_errors(e, C)
    assert np.sum(u**2, axis=1) == pytest.approx(nees(e, C), rel=1e-9)
    C[3] = -np.eye(3)
    e[5, 1] = np.nan
    u = whitened_errors(e, C)
    assert np.isnan(u[[3, 5]]).all() and np.isfinite(np.delete(u, [3, 5], 0)).all()
    with pytest.raises(ValueError, match="whitened_errors"):
        whitened_errors(e[:, :2], C)


@pytest.mark.parametrize(("seed", "rho"), [(0, 0.0), (1, 0.5), (2, 0.9), (3, 0.97)])
def test_lag1_correlation_and_effective_frames_of_a_long_ar1_series(seed: int,
                                                                    rho: float) -> None:
    rng = np.random.default_rng(seed)
    C = _random_spd(rng, 4000)
    u = whitened_errors(_ar1_errors(rng, C, rho), C)
    assert lag1_correlation(u) == pytest.approx(rho, abs=0.03)
    expect = 4000 * (1 - rho**2) / (1 + rho**2)
    assert effective_frames(u) == pytest.approx(expect, rel=0.2)


def test_effective_frames_edge_cases() -> None:
    assert np.isnan(effective_frames(np.full((3, 3), np.nan)))
    assert effective_frames(np.zeros((5, 3))) == 5.0  # no correlation to measure
    alternating = np.array([[1.0, 0, 0], [-1.0, 0, 0]] * 10)
    assert effective_frames(alternating) == 20.0  # a negative correlation counts as none
    assert effective_frames(np.ones((30, 3))) == 1.0  # a steady bias: one frame's worth
    with pytest.raises(ValueError, match="lag1_correlation"):
        lag1_correlation(np.zeros(4))


def test_the_interval_and_the_chance_of_full_coverage() -> None:
    lo, hi = consistent_nees_interval(1e6)
    assert lo == pytest.approx(3.0, abs=0.01) and hi == pytest.approx(3.0, abs=0.01)
    lo, hi = consistent_nees_interval(1.0)
    assert lo < 0.25 < 9.0 < hi  # chi2(3) itself
    # a consistent filter shows a coverage of 1.000 on more than 5 % of drives of up to
    # 100 independent frames
    assert all_inside_probability(100) > 0.05 > all_inside_probability(101)
    with pytest.raises(ValueError, match="consistent_nees_interval"):
        consistent_nees_interval(0.0)
    assert nees_verdict(float("nan"), 10.0) == "n/a"
    assert nees_verdict(3.0, float("nan")) == "n/a"


def test_the_verdict_holds_its_probability_on_short_correlated_drives() -> None:
    """Seeded drives of 60 frames whose whitened error is an AR(1) with correlation 0.9 (a
    fused track's error wanders from frame to frame): with the right covariance the verdict
    is "consistent" on about the nominal 95 % of them (measured 0.943), with a covariance 4x
    too large "too wide" on most (measured 0.930), 4x too small "overconfident" on all
    (measured 1.000)."""
    verdicts: dict[str, list[str]] = {"right": [], "wide": [], "tight": []}
    for seed in range(300):
        rng = np.random.default_rng(seed)
        C = _random_spd(rng, 60)
        e = _ar1_errors(rng, C, 0.9)
        for name, factor in (("right", 1.0), ("wide", 4.0), ("tight", 0.25)):
            Cf = factor * C
            n_eff = effective_frames(whitened_errors(e, Cf))
            verdicts[name].append(nees_verdict(float(np.mean(nees(e, Cf))), n_eff))
    share = {k: float(np.mean([v == w for v in verdicts[k]])) for k, w in
             (("right", "consistent"), ("wide", "too wide"), ("tight", "overconfident"))}
    assert share["right"] >= 0.90, share
    assert share["wide"] >= 0.85, share
    assert share["tight"] >= 0.95, share
