"""The three-cornered hat: the error levels of three estimators from their differences alone."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import chain_relative, make_T, so3_exp
from odofuse.core.metrics import rpe
from odofuse.core.three_cornered_hat import three_cornered_hat
from odofuse.core.types import Trajectory


def _noisy(T: np.ndarray, sigma_m: float, sigma_rad: float,
           rng: np.random.Generator) -> np.ndarray:
    """``T @ dT`` with dT of per-axis translation noise sigma_m and rotation noise sigma_rad."""
    dT = np.stack([make_T(so3_exp(rng.normal(0.0, sigma_rad, 3)), rng.normal(0.0, sigma_m, 3))
                   for _ in range(len(T))])
    return T @ dT


def _chained(T_rel: np.ndarray) -> Trajectory:
    """The trajectory whose one-frame relative poses are ``T_rel`` (N, 4, 4)."""
    T = chain_relative(T_rel)
    return Trajectory(0.1 * np.arange(len(T)), T, "w", "b")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_three_cornered_hat_recovers_independent_error_levels(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 4000
    T = np.stack([make_T(so3_exp(rng.normal(0, 0.02, 3)), np.array([0, 0, 1.0])
                         + rng.normal(0, 0.05, 3)) for _ in range(n)])
    sig = {"x": (0.002, 0.0002), "a": (0.004, 0.0004), "b": (0.008, 0.0001)}
    est = {k: _chained(_noisy(T, s_m, s_r, rng)) for k, (s_m, s_r) in sig.items()}
    msd = {}
    for p in est:
        for q in est:
            if p != q:
                r = rpe(est[p], est[q])  # one-frame pairs: the relative poses' differences
                msd[(p, q)] = (np.mean(r["trans_m"] ** 2), np.mean(r["rot_rad"] ** 2))
    for x, (a, b) in {"x": ("a", "b"), "a": ("x", "b"), "b": ("x", "a")}.items():
        for k in (0, 1):
            var = three_cornered_hat(msd[(x, a)][k], msd[(x, b)][k], msd[(a, b)][k])
            assert np.sqrt(var) == pytest.approx(np.sqrt(3) * sig[x][k], rel=0.15)


def test_three_cornered_hat_clips_negative() -> None:
    assert three_cornered_hat(1.0, 1.0, 5.0) == 0.0
