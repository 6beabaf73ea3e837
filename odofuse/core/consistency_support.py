"""How much a drive can say about a filter's consistency: effective frames and NEES bounds.

The NEES and 3-sigma coverage of :mod:`odofuse.core.consistency` are averages over frames,
and a fused track's errors are far from independent from frame to frame: the error of one
frame is mostly the error of the one before. A drive of ``N`` frames then holds far fewer
independent checks of the covariance than ``N``, and on a short drive a consistent filter
shows a coverage of 1.000 (every frame inside its 3-sigma ellipsoid) more often than not:
with ``n`` independent frames it does so with probability ``0.9707^n``, above 5 % up to
``n = 100``.

:func:`effective_frames` takes the error whitened by each frame's stated covariance
(``u_k = L_k^-1 e_k``, ``C_k = L_k L_k^T``: unit white noise for a consistent filter) and
its lag-1 autocorrelation ``rho``, pooled over the axes and taken about zero (a steady bias
counts as correlation). For a Gaussian AR(1) series the mean of ``u_k^2`` has the variance
of ``N (1 - rho^2) / (1 + rho^2)`` independent terms (``cov(u_k^2, u_{k+j}^2) = 2
rho^(2j)``), which is the count returned. A mean NEES inside
:func:`consistent_nees_interval` of that count is what a consistent filter shows at the
given probability (the mean of ``n`` independent chi-square(3) terms is ``chi2(3 n) / n``);
above it the filter is overconfident, below it too wide (:func:`nees_verdict`). The AR(1)
model is an approximation: a fused track's error wanders more like a random walk between
fixes, and a lag-1 correlation estimated on a short series is biased low, so the count is,
if anything, too high and the interval too narrow.

Pure numpy/scipy; no I/O.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.stats import chi2

__all__ = ["whitened_errors", "lag1_correlation", "effective_frames",
           "consistent_nees_interval", "all_inside_probability", "nees_verdict"]

_INSIDE_3SIGMA = float(chi2.cdf(9.0, 3))
"""``P(chi2_3 <= 9)`` (:data:`odofuse.core.consistency.CHI2_3DOF_3SIGMA_COVERAGE`)."""

Verdict = Literal["consistent", "overconfident", "too wide", "n/a"]


def whitened_errors(err: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """(N, D) errors whitened by their covariances: ``L_k^-1 e_k`` with ``C_k = L_k L_k^T``.

    Parameters
    ----------
    err : (N, D) errors (e.g. position, m). cov : (N, D, D) their covariances (m^2).

    Returns
    -------
    (N, D) unit-free; a row is NaN where the error or covariance is not finite or the
    covariance is not positive definite.
    """
    e = np.asarray(err, dtype=float)
    C = np.asarray(cov, dtype=float)
    if e.ndim != 2 or C.shape != e.shape + (e.shape[1],):
        raise ValueError(f"whitened_errors: errors (N, D) and covariances (N, D, D), got "
                         f"{e.shape} and {C.shape}")
    out = np.full(e.shape, np.nan)
    for k in range(len(e)):
        if not (np.all(np.isfinite(e[k])) and np.all(np.isfinite(C[k]))):
            continue
        try:
            L = np.linalg.cholesky(0.5 * (C[k] + C[k].T))
        except np.linalg.LinAlgError:
            continue
        out[k] = np.linalg.solve(L, e[k])
    return out


def lag1_correlation(u: np.ndarray) -> float:
    """Lag-1 autocorrelation of a (N, D) series about zero, pooled over its columns:
    ``sum u_k . u_{k+1} / sum |u_k|^2`` over the consecutive pairs whose rows are finite
    (NaN with no such pair or a zero series)."""
    u = np.asarray(u, dtype=float)
    if u.ndim != 2:
        raise ValueError(f"lag1_correlation: a (N, D) series, got shape {u.shape}")
    ok = np.all(np.isfinite(u), axis=1)
    pair = ok[:-1] & ok[1:]
    if not pair.any():
        return float("nan")
    a, b = u[:-1][pair], u[1:][pair]
    den = 0.5 * (np.sum(a * a) + np.sum(b * b))
    return float(np.sum(a * b) / den) if den > 0 else float("nan")


def effective_frames(u: np.ndarray) -> float:
    """How many independent frames the mean of ``|u_k|^2`` of a whitened (N, D) error
    series is worth: ``N (1 - rho^2) / (1 + rho^2)`` with ``rho`` its
    :func:`lag1_correlation`, clipped to [0, 1) (N: the finite rows; NaN with none).

    A negative correlation is taken as none (it would make the count exceed ``N``)."""
    u = np.asarray(u, dtype=float)
    n = int(np.sum(np.all(np.isfinite(u), axis=1))) if u.ndim == 2 else 0
    if n == 0:
        return float("nan")
    rho = lag1_correlation(u)
    if not np.isfinite(rho):
        return float(n)
    r2 = min(max(rho, 0.0), 1.0 - 1e-9) ** 2
    return float(max(1.0, n * (1.0 - r2) / (1.0 + r2)))


def consistent_nees_interval(n_eff: float, prob: float = 0.95, dim: int = 3
                             ) -> tuple[float, float]:
    """Central ``prob`` interval of the mean NEES of a consistent ``dim``-D filter over
    ``n_eff`` independent frames: ``chi2(dim n_eff) / n_eff`` (its mean is ``dim``)."""
    if not n_eff > 0 or not 0.0 < prob < 1.0:
        raise ValueError(f"consistent_nees_interval: n_eff > 0 and 0 < prob < 1, got "
                         f"{n_eff}, {prob}")
    lo, hi = chi2.ppf([(1.0 - prob) / 2.0, (1.0 + prob) / 2.0], dim * n_eff)
    return float(lo / n_eff), float(hi / n_eff)


def all_inside_probability(n_eff: float) -> float:
    """Probability that a consistent 3-D filter has every one of ``n_eff`` independent
    frames inside its 3-sigma ellipsoid (a coverage of 1.000): ``0.9707^n_eff``."""
    return float(_INSIDE_3SIGMA ** float(n_eff))


def nees_verdict(nees_mean: float, n_eff: float, prob: float = 0.95) -> Verdict:
    """``"consistent"`` where ``nees_mean`` lies in :func:`consistent_nees_interval`,
    ``"overconfident"`` above it, ``"too wide"`` below it, ``"n/a"`` without figures."""
    if not (np.isfinite(n_eff) and n_eff > 0) or np.isnan(nees_mean):
        return "n/a"
    lo, hi = consistent_nees_interval(n_eff, prob)
    if nees_mean > hi:
        return "overconfident"
    return "too wide" if nees_mean < lo else "consistent"
