"""The GPS sigma of fixes that state none, estimated from the joint filter's innovations.

A real receiver's fixes (``gps.simulate=false``) may come without a covariance and without
a figure in the config (``gps.sigma_m``), and a drive may have no ground truth to measure
one against. The joint filter's GPS innovation log-likelihood (``info["gps_loglik"]``:
``sum -0.5 (d2 + log det S + 3 log 2 pi)`` over the fixes, rejected ones included; no
ground truth in it) is then the evidence the fixes give for a sigma:
:func:`estimate_gps_sigma` maximises it over the per-axis horizontal sigma (the vertical
one is ``fusion.joint.gps.vertical_factor`` times it, as in the filter). The search is
one-dimensional in ``log sigma``: the log-likelihood is evaluated on a grid (9 points over
0.3-20 m by default), then refined by a bounded Brent search between the grid neighbours of
the best point, each evaluation one causal run of the filter (no smoother) over the whole
drive: about 20 runs. The sigma found is the white-noise figure that best explains the
innovations; a receiver's slowly varying error is partly taken up by the filter's position
random walk (``fusion.joint.motion.pos_rw_m_per_sqrt_s``), so it is not the fixes' error
against a truth (``sigma=ground_truth`` measures that where a truth exists).

Pure numpy/scipy: no files, no Hydra.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from odofuse.errors import FusionError
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import JointParams, run_joint

__all__ = ["GpsSigmaEstimate", "maximise_loglik", "joint_gps_loglik", "estimate_gps_sigma",
           "SIGMA_SEARCH_M"]

SIGMA_SEARCH_M: tuple[float, float, int] = (0.3, 20.0, 9)
"""Default search: lowest and highest sigma (m) and the number of log-spaced grid points."""


@dataclass(frozen=True)
class GpsSigmaEstimate:
    """The maximum-likelihood GPS sigma and the evaluations that found it.

    Attributes
    ----------
    sigma_m : per-axis horizontal sigma (m) with the highest log-likelihood.
    loglik : its log-likelihood.
    sigmas_m, logliks : every sigma evaluated (grid, then refinement) and its value.
    at_bound : the maximum is at an end of the search range (the sigma may lie beyond it).
    """

    sigma_m: float
    loglik: float
    sigmas_m: tuple[float, ...]
    logliks: tuple[float, ...]
    at_bound: bool

    def detail(self) -> str:
        """One line for ``SensorSigma.detail`` and the run's record."""
        lo, hi = min(self.sigmas_m), max(self.sigmas_m)
        note = (f"maximum of the joint filter's GPS innovation log-likelihood over "
                f"{len(self.sigmas_m)} causal runs, sigma {lo:.3g}-{hi:.3g} m: "
                f"{self.sigma_m:.4g} m (log-likelihood {self.loglik:.6g})")
        if self.at_bound:
            note += "; at the bound of the search range"
        return note


def maximise_loglik(loglik: Callable[[float], float], lo_m: float = SIGMA_SEARCH_M[0],
                    hi_m: float = SIGMA_SEARCH_M[1], n_grid: int = SIGMA_SEARCH_M[2],
                    rel_tol: float = 0.01, what: str = "GPS sigma") -> GpsSigmaEstimate:
    """Maximise ``loglik(sigma)`` over ``[lo_m, hi_m]``: log grid, then bounded Brent.

    Parameters
    ----------
    loglik : sigma (m) -> log-likelihood (NaN counts as -inf).
    lo_m, hi_m : search range (m), ``0 < lo_m < hi_m``. n_grid : grid points (>= 3).
    rel_tol : relative tolerance of the refined sigma.
    what : the figure searched, for the error messages (any positive noise figure:
        :mod:`odofuse.fusion.pos_rw` searches the position random walk with it).

    Raises
    ------
    FusionError : a bad range, or no finite log-likelihood on the grid.
    """
    if not (0.0 < lo_m < hi_m and np.isfinite(hi_m)) or n_grid < 3:
        raise FusionError(f"{what} search: need 0 < lo < hi and >= 3 grid points, got "
                          f"{lo_m}, {hi_m}, {n_grid}")
    seen: dict[float, float] = {}

    def f(sigma: float) -> float:
        if sigma not in seen:
            value = float(loglik(float(sigma)))
            seen[sigma] = value if np.isfinite(value) else -np.inf
        return seen[sigma]

    grid = np.geomspace(lo_m, hi_m, n_grid)
    values = np.array([f(float(s)) for s in grid])
    if not np.isfinite(values).any():
        raise FusionError(f"{what} search: the log-likelihood is not finite at any value "
                          f"of {grid.round(4).tolist()}")
    k = int(np.argmax(values))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    # every evaluation lands in ``seen``: the best of them is the answer
    minimize_scalar(lambda x: -f(float(np.exp(x))), bounds=(np.log(a), np.log(b)),
                    method="bounded", options={"xatol": np.log1p(rel_tol)})
    best = max(seen, key=lambda s: seen[s])
    at_bound = bool(best <= lo_m * (1 + rel_tol) or best >= hi_m / (1 + rel_tol))
    order = list(seen)
    return GpsSigmaEstimate(float(best), seen[best], tuple(order),
                            tuple(seen[s] for s in order), at_bound)


@dataclass(frozen=True)
class _Candidate:
    """A trial GPS sigma, as the filter reads a ``SensorSigma``."""

    position_m: float
    orientation_rad: float | None = None


def joint_gps_loglik(inputs: FusionInputs, params: JointParams,
                     sensors: frozenset[str]) -> Callable[[float], float]:
    """``sigma (m) -> gps_loglik`` of a causal run (no smoother) of the joint filter over
    ``inputs`` with ``sensors`` (which must hold ``"gps"``) and that GPS sigma; a fix's
    stated covariance (``GpsFixes.cov_enu_m2``) is its noise whatever the sigma."""
    if "gps" not in sensors:
        raise FusionError("GPS sigma search: the sensors fused hold no GPS")
    causal = dataclasses.replace(
        params, smoother=dataclasses.replace(params.smoother, enabled=False))
    # the forward pass from ``inputs.init``, the one a smoothed run's GPS likelihood is of
    inputs = dataclasses.replace(inputs, init_causal=None)

    def loglik(sigma_m: float) -> float:
        trial = dataclasses.replace(inputs, sigmas={**inputs.sigmas,
                                                    "gps": _Candidate(sigma_m)})  # type: ignore[dict-item]
        return float(run_joint(trial, causal, sensors).info["gps_loglik"])

    return loglik


def estimate_gps_sigma(inputs: FusionInputs, params: JointParams | None = None,
                       sensors: frozenset[str] | None = None,
                       lo_m: float = SIGMA_SEARCH_M[0], hi_m: float = SIGMA_SEARCH_M[1],
                       n_grid: int = SIGMA_SEARCH_M[2]) -> GpsSigmaEstimate:
    """The GPS sigma that maximises the joint filter's GPS innovation log-likelihood
    (module docstring).

    Parameters
    ----------
    inputs : the fusion inputs (their GPS sigma, if any, is ignored).
    params : the joint filter's settings (defaults if None; run without the smoother).
    sensors : the sensors fused in the search, holding ``"gps"``; None: every sensor the
        inputs have.
    lo_m, hi_m, n_grid : the search range (m) and its grid.
    """
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    return maximise_loglik(joint_gps_loglik(inputs, params or JointParams(), sensors),
                           lo_m, hi_m, n_grid)
