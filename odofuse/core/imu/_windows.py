"""Means and standard deviations over sliding time windows (prefix sums)."""

from __future__ import annotations

import numpy as np

__all__ = ["window_bounds", "window_mean_std", "window_mean_1d"]


def window_bounds(t_s: np.ndarray, half_window_s: float) -> tuple[np.ndarray, np.ndarray]:
    tol = 1e-9 * max(1.0, float(abs(t_s[-1] - t_s[0])))
    lo = np.searchsorted(t_s, t_s - half_window_s - tol, side="left")
    hi = np.searchsorted(t_s, t_s + half_window_s + tol, side="right")
    return lo, hi


def window_mean_std(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, ...]:
    """Mean and population std of ``x`` (N, D) over index windows ``[lo, hi)`` (prefix sums)."""
    x = x - x.mean(axis=0)  # better conditioned sums
    c1 = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    c2 = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x * x, axis=0)])
    n = (hi - lo)[:, None].astype(float)
    mean = (c1[hi] - c1[lo]) / n
    var = np.maximum((c2[hi] - c2[lo]) / n - mean**2, 0.0)
    return mean, np.sqrt(var)


def window_mean_1d(t_s: np.ndarray, x: np.ndarray, half_window_s: float) -> np.ndarray:
    lo, hi = window_bounds(t_s, half_window_s)
    mean, _ = window_mean_std(x[:, None], lo, hi)
    return mean[:, 0] + x.mean()
