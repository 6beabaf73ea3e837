"""How well GPS fixes can fix a track's heading: the floor of any absolute track's heading.

A track whose shape is exact (every relative motion right) is still placed in the world by
the fixes. Fitted to N fixes ``z_i = R(theta) r_i + t + n_i`` with white horizontal noise
of ``sigma_m`` per axis, its heading ``theta`` (translation free) has the Fisher information
``sum |r_i - r_mean|^2 / sigma_m^2``: a fix moves the fitted heading by its error across
the track over its distance from the track's centre. On a drive of a few seconds that is
the best heading any GPS-fused track can state, however good its VO and gyro are, and what
a track anchored on the true first pose is to be compared with. Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rigid_fit_heading_sigma_rad", "within_probability"]


def rigid_fit_heading_sigma_rad(p_xy_m: np.ndarray, sigma_m: float) -> float:
    """Std (rad) of the heading of an exactly shaped track fitted to fixes at ``p_xy_m``.

    Parameters
    ----------
    p_xy_m : (N, 2) the true horizontal positions of the fixes (m, any level frame).
    sigma_m : the fixes' white noise std per horizontal axis (m), > 0.

    Returns
    -------
    ``sigma_m / sqrt(sum |p_i - p_mean|^2)``, the Cramer-Rao bound of the heading with the
    translation free; ``inf`` where the fixes do not spread (fewer than 2, or one point).
    """
    p = np.asarray(p_xy_m, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"p_xy_m: expected shape (N, 2), got {p.shape}")
    if not (math.isfinite(sigma_m) and sigma_m > 0):
        raise ValueError(f"sigma_m: expected a finite value > 0, got {sigma_m}")
    if not np.isfinite(p).all():
        raise ValueError("p_xy_m: holds NaN or inf")
    spread_m2 = float(np.sum((p - p.mean(axis=0)) ** 2)) if len(p) else 0.0
    return math.inf if spread_m2 <= 0.0 else sigma_m / math.sqrt(spread_m2)


def within_probability(bound: float, sigma: float) -> float:
    """P(|x| <= bound) for a zero-mean normal ``x`` of std ``sigma`` (``erf``); 0 where
    ``sigma`` is inf, 1 where it is 0 and ``bound`` >= 0."""
    if bound < 0:
        return 0.0
    if sigma == 0:
        return 1.0
    return 0.0 if math.isinf(sigma) else math.erf(bound / (sigma * math.sqrt(2.0)))
