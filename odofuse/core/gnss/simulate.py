"""Simulated and recorded GPS fixes: the error models (white, Gauss-Markov, multipath) added
to an RTK-grade truth, and the outage windows cut out of any fixes.

:func:`simulate_gps` degrades an RTK-grade truth (KITTI's OXTS) to a chosen service class
with a seeded generator, and cuts fixes out over outage windows (tunnels). The error of
each fix (:func:`gps_errors`, ``GpsParams.error_model``) is ``"white"`` (independent per
fix, the thesis's model) or ``"gauss_markov"``: first-order Gauss-Markov per axis with the
same std and a correlation time (real receivers' errors are correlated over tens of
seconds), optionally plus multipath jumps (horizontal offsets of a few metres that start
at random, a Poisson process, and last some seconds). Real fixes (a bag's ``NavSatFix``,
an NMEA log) are used as recorded (:func:`recorded_gps`: only the outage windows apply).
"""

from __future__ import annotations

import numpy as np

from odofuse.core.gnss.params import GpsParams
from odofuse.core.noise import gauss_markov
from odofuse.core.types import GpsFixes

__all__ = ["drop_fixes_at", "gps_errors", "outage_mask", "recorded_gps", "simulate_gps"]

# WGS-84, for the first-order lla update of simulated fixes.
_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3


def recorded_gps(fixes: GpsFixes, params: GpsParams) -> GpsFixes:
    """Real fixes used as recorded (``gps.simulate=false``): no error added; the fixes
    inside ``params.outages_s`` are removed (a planned outage, like :func:`simulate_gps`'s)."""
    return fixes.slice(~outage_mask(fixes.t_s, params.outages_s))


def drop_fixes_at(fixes: GpsFixes, t_drop_s: np.ndarray) -> GpsFixes:
    """``fixes`` without those stamped at one of the times ``t_drop_s`` (s, exact match)."""
    return fixes.slice(~np.isin(np.asarray(fixes.t_s, float), np.asarray(t_drop_s, float)))


def outage_mask(t_s: np.ndarray, outages_s: tuple[tuple[float, float], ...]) -> np.ndarray:
    """(N,) bool, True where ``t_s - t_s[0]`` falls inside one of the ``(start, end)`` windows."""
    from odofuse.core.faults import in_windows

    t = np.asarray(t_s, dtype=float)
    return in_windows(t - t[0] if len(t) else t, outages_s)


def _enu_offset_to_dlla(lla_deg_deg_m: np.ndarray, d_enu_m: np.ndarray) -> np.ndarray:
    """First-order (N, 3) change of lat, lon (deg), alt (m) for small ENU offsets (N, 3) (m)."""
    lat = np.radians(lla_deg_deg_m[:, 0])
    h = lla_deg_deg_m[:, 2]
    w = np.sqrt(1.0 - _WGS84_E2 * np.sin(lat) ** 2)
    r_meridian = _WGS84_A_M * (1.0 - _WGS84_E2) / w**3 + h
    r_normal = (_WGS84_A_M / w + h) * np.cos(lat)
    return np.stack(
        [
            np.degrees(d_enu_m[:, 1] / r_meridian),
            np.degrees(d_enu_m[:, 0] / r_normal),
            d_enu_m[:, 2],
        ],
        axis=1,
    )


def _multipath(t: np.ndarray, params: GpsParams, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) multipath offsets: jumps starting as a Poisson process of rate
    ``multipath_rate_hz``, each a horizontal offset of ``U(0.5, 1.5) multipath_m`` in a random
    direction held for ``multipath_duration_s`` (overlapping jumps add)."""
    out = np.zeros((len(t), 3))
    if params.multipath_rate_hz <= 0 or params.multipath_m <= 0 or len(t) == 0:
        return out
    span = float(t[-1] - t[0])
    n = rng.poisson(params.multipath_rate_hz * span)
    start = t[0] + rng.uniform(0.0, span, n)
    size = params.multipath_m * rng.uniform(0.5, 1.5, n)
    az = rng.uniform(-np.pi, np.pi, n)
    for t0, r, a in zip(start, size, az):
        on = (t >= t0) & (t < t0 + params.multipath_duration_s)
        out[on, 0] += r * np.cos(a)
        out[on, 1] += r * np.sin(a)
    return out


def gps_errors(t_s: np.ndarray, params: GpsParams, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) ENU position errors (m) of fixes at the times ``t_s`` (s), per
    ``params.error_model``.

    ``"white"``: ``N(0, sigma_enu^2)`` independent per fix and axis (the draw of the thesis
    model: ``rng.standard_normal((N, 3)) * sigma_enu``). ``"gauss_markov"``:
    :func:`odofuse.core.noise.gauss_markov` per axis with std ``sigma_enu`` and
    ``correlation_time_s``, so ``E[e_j e_k] = sigma^2 exp(-|t_j - t_k| / tau)``. Multipath
    jumps (:attr:`GpsParams.multipath_rate_hz`) are added to either, drawn from a child
    stream of ``rng`` (the white draw is unchanged by them).
    """
    t = np.asarray(t_s, dtype=float)
    r_mp = rng.spawn(1)[0]
    if params.error_model == "white":
        err = rng.standard_normal((len(t), 3)) * params.sigma_enu_m
    else:
        err = gauss_markov(t, params.sigma_enu_m, params.correlation_time_s, rng, dims=3)
    return err + _multipath(t, params, r_mp)


def simulate_gps(truth: GpsFixes, params: GpsParams, rng: np.random.Generator) -> GpsFixes:
    """Degrade true fixes to the service class of ``params``.

    The errors of :func:`gps_errors` (by default white Gaussian noise, independent per axis
    and per fix, with sigmas :attr:`GpsParams.sigma_enu_m`) are added to the ENU positions;
    fixes inside the outage windows are then removed (the noise is drawn for every fix
    first, so an outage does not change the noise of the fixes it keeps). The geodetic
    ``lla`` is moved by the same offset to first order (meridian and normal radii of WGS-84
    at each fix): for offsets of metres its error is below a micrometre, so ``lla`` and
    ``p_enu_m`` stay consistent without needing the geodesy module.

    Parameters
    ----------
    truth : RTK-grade fixes (KITTI OXTS).
    params : service, unit, sigma, vertical factor, outages.
    rng : seeded generator (the only source of randomness).

    Returns
    -------
    New :class:`GpsFixes`; possibly fewer fixes than ``truth``.
    """
    noise = gps_errors(truth.t_s, params, rng)
    keep = ~outage_mask(truth.t_s, params.outages_s)
    lla = truth.lla_deg_deg_m + _enu_offset_to_dlla(truth.lla_deg_deg_m, noise)
    return GpsFixes(truth.t_s, lla, truth.p_enu_m + noise).slice(keep)
