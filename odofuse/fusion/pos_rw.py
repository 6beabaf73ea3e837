"""The joint filter's position random walk, estimated from its GPS innovations.

``fusion.joint.motion.pos_rw_m_per_sqrt_s`` stands for what moves the GPS fixes without the
car moving: a receiver's slowly varying error, a reference solution that wanders when it is
not RTK. How much of that a drive's fixes have is a property of the receiver and the sky,
not of the filter, so one figure for every drive is a compromise: too little and the filter
averages across a jump of the fixes, too much and it forgets the heading and position the
fixes gave it (which is what carries it through an outage). With
``fusion.joint.motion.estimate_pos_rw`` (the default) each GPS-fused model takes the
random walk that maximises its own GPS innovation log-likelihood (``info["gps_loglik"]`` of
:func:`odofuse.fusion.joint.run_joint`: no ground truth in it), the same evidence
:mod:`odofuse.fusion.gps_sigma` reads for a sigma: a log grid of
:data:`POS_RW_SEARCH_M_PER_SQRT_S` (the lowest value stands for none), then a bounded Brent
search between the best point's neighbours, each evaluation one causal run (no smoother).
The GPS sigma is held at the run's (stated, calibrated or itself estimated).

Pure numpy/scipy: no files, no Hydra.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from odofuse.errors import FusionError
from odofuse.fusion.gps_sigma import maximise_loglik
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import JointParams, run_joint

__all__ = ["PosRwEstimate", "POS_RW_SEARCH_M_PER_SQRT_S", "pos_rw_loglik", "estimate_pos_rw",
           "with_pos_rw"]

POS_RW_SEARCH_M_PER_SQRT_S: tuple[float, float, int, float] = (0.003, 0.3, 5, 0.1)
"""Default search: lowest and highest random walk (m/sqrt(s)), the number of log-spaced grid
points and the refinement's relative tolerance (the log-likelihood is flat near its
maximum: a tenth changes the fused track by millimetres)."""


@dataclass(frozen=True)
class PosRwEstimate:
    """The maximum-likelihood position random walk and the evaluations that found it.

    Attributes
    ----------
    pos_rw_m_per_sqrt_s : the random walk (m/sqrt(s)) with the highest log-likelihood.
    loglik : its GPS innovation log-likelihood.
    values_m_per_sqrt_s, logliks : every value evaluated (grid, then refinement) and its
        log-likelihood.
    at_bound : the maximum is at an end of the search range (at the low end: the fixes show
        no wander the filter can tell from their noise).
    """

    pos_rw_m_per_sqrt_s: float
    loglik: float
    values_m_per_sqrt_s: tuple[float, ...]
    logliks: tuple[float, ...]
    at_bound: bool

    def record(self) -> dict[str, Any]:
        """The JSON record of the search (``info["pos_rw_estimate"]`` of a fused result)."""
        return {"pos_rw_m_per_sqrt_s": self.pos_rw_m_per_sqrt_s, "loglik": self.loglik,
                "values_m_per_sqrt_s": list(self.values_m_per_sqrt_s),
                "logliks": list(self.logliks), "at_bound": self.at_bound}


def with_pos_rw(params: JointParams, pos_rw_m_per_sqrt_s: float) -> JointParams:
    """``params`` with that position random walk (m/sqrt(s)) and the search off."""
    return dataclasses.replace(params, motion=dataclasses.replace(
        params.motion, pos_rw_m_per_sqrt_s=float(pos_rw_m_per_sqrt_s), estimate_pos_rw=False))


def pos_rw_loglik(inputs: FusionInputs, params: JointParams,
                  sensors: frozenset[str]) -> Callable[[float], float]:
    """``pos_rw (m/sqrt(s)) -> gps_loglik`` of a causal run (no smoother) of the joint filter
    over ``inputs`` with ``sensors`` (which must hold ``"gps"``)."""
    if "gps" not in sensors:
        raise FusionError("position random walk search: the sensors fused hold no GPS")
    causal = dataclasses.replace(
        params, smoother=dataclasses.replace(params.smoother, enabled=False))
    # the forward pass from ``inputs.init``, the one a smoothed run's GPS likelihood is of
    inputs = dataclasses.replace(inputs, init_causal=None)

    def loglik(pos_rw: float) -> float:
        return float(run_joint(inputs, with_pos_rw(causal, pos_rw), sensors).info["gps_loglik"])

    return loglik


def estimate_pos_rw(inputs: FusionInputs, params: JointParams,
                    sensors: frozenset[str],
                    search: tuple[float, float, int, float] = POS_RW_SEARCH_M_PER_SQRT_S
                    ) -> PosRwEstimate:
    """The position random walk that maximises the joint filter's GPS innovation
    log-likelihood of ``sensors`` over ``inputs`` (module docstring).

    Parameters
    ----------
    inputs : the fusion inputs, with their GPS sigma. params : the filter's other settings.
    sensors : the sensors fused, holding ``"gps"``.
    search : ``(lowest, highest, grid points, relative tolerance)``, m/sqrt(s).

    Raises
    ------
    FusionError : no GPS among ``sensors``, a bad range, or no finite log-likelihood.
    """
    lo, hi, n_grid, rel_tol = search
    est = maximise_loglik(pos_rw_loglik(inputs, params, frozenset(sensors)), lo, hi,
                          int(n_grid), rel_tol, what="position random walk")
    return PosRwEstimate(est.sigma_m, est.loglik, est.sigmas_m, est.logliks, est.at_bound)
