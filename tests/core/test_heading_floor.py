"""``odofuse.core.gnss.heading_floor``: the heading floor of a track fitted to GPS fixes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odofuse.core.gnss.heading_floor import rigid_fit_heading_sigma_rad, within_probability


def _fitted_heading_rad(r: np.ndarray, z: np.ndarray) -> float:
    """The least-squares rotation (2-D Kabsch) taking the shape ``r`` onto the fixes ``z``."""
    a, b = r - r.mean(axis=0), z - z.mean(axis=0)
    return math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])),
                      float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_bound_is_the_spread_of_fitted_headings(seed: int) -> None:
    """Over 4000 noise draws the heading of the least-squares fit of a drive's exact shape
    to its fixes spreads as the bound says (within 5 %), on a curved random drive."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(30, 120))
    yaw = np.cumsum(rng.normal(0.0, 0.02, n))
    step = rng.uniform(0.5, 1.5)
    r = np.cumsum(step * np.c_[np.cos(yaw), np.sin(yaw)], axis=0)
    sigma_m = float(rng.uniform(0.5, 3.0))
    truth = 0.3
    c, s = math.cos(truth), math.sin(truth)
    placed = r @ np.array([[c, s], [-s, c]]) + rng.normal(0.0, 100.0, 2)
    fits = np.array([_fitted_heading_rad(r, placed + rng.normal(0.0, sigma_m, (n, 2)))
                     for _ in range(4000)])
    bound = rigid_fit_heading_sigma_rad(placed, sigma_m)
    assert abs(float(np.mean(fits)) - truth) < 4 * bound / math.sqrt(4000)
    assert float(np.std(fits)) == pytest.approx(bound, rel=0.05)


def test_a_longer_drive_fixes_the_heading_better() -> None:
    """Along a straight line of n fixes a metre apart the bound is sigma * sqrt(12 / (n^3 -
    n)): four times the fixes, eight times better."""
    line = lambda n: np.c_[np.arange(n, dtype=float), np.zeros(n)]  # noqa: E731
    assert rigid_fit_heading_sigma_rad(line(50), 1.5) == pytest.approx(
        1.5 * math.sqrt(12 / (50**3 - 50)))
    ratio = rigid_fit_heading_sigma_rad(line(50), 1.5) / rigid_fit_heading_sigma_rad(
        line(200), 1.5)
    assert ratio == pytest.approx(8.0, rel=0.01)


def test_fixes_that_do_not_spread_fix_no_heading() -> None:
    assert rigid_fit_heading_sigma_rad(np.zeros((5, 2)), 1.0) == math.inf
    assert rigid_fit_heading_sigma_rad(np.zeros((0, 2)), 1.0) == math.inf
    assert within_probability(0.1, math.inf) == 0.0


@pytest.mark.parametrize(("p", "sigma", "match"), [
    (np.zeros((4, 3)), 1.0, "shape"), (np.full((4, 2), np.nan), 1.0, "NaN"),
    (np.zeros((4, 2)), 0.0, "sigma_m"), (np.zeros((4, 2)), float("nan"), "sigma_m")])
def test_bad_input_is_named(p: np.ndarray, sigma: float, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        rigid_fit_heading_sigma_rad(p, sigma)


def test_within_probability_is_the_normal_s() -> None:
    assert within_probability(1.0, 1.0) == pytest.approx(0.6827, abs=1e-4)
    assert within_probability(3.0, 1.0) == pytest.approx(0.9973, abs=1e-4)
    assert within_probability(0.0, 0.0) == 1.0
    assert within_probability(-1.0, 1.0) == 0.0
