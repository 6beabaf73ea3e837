"""The joint filter's position random walk, estimated from its GPS innovations."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.types import GpsFixes
from odofuse.errors import FusionError
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import Smoother
from odofuse.fusion.pos_rw import estimate_pos_rw, with_pos_rw
from tests.fusion import synth

IMU_GPS = frozenset({"imu", "gps"})
VERTICAL = JointParams().gps.vertical_factor


def _inputs(wander_m_per_sqrt_s: float, seed: int, n: int = 400) -> FusionInputs:
    """A circle drive whose fixes carry white noise of 1 m per axis plus a random walk of
    ``wander_m_per_sqrt_s`` (what a receiver's slowly varying error looks like)."""
    drive = synth.circle_drive(n=n)
    rng = np.random.default_rng(seed)
    t = drive.truth.t_s
    dt = np.diff(t, prepend=t[0])[:, None]
    walk = np.cumsum(rng.standard_normal((n, 3)) * wander_m_per_sqrt_s * np.sqrt(dt), axis=0)
    white = rng.standard_normal((n, 3)) * np.array([1.0, 1.0, VERTICAL])
    gps = GpsFixes(t, np.zeros((n, 3)), drive.truth.p_world_m + white + walk)
    return FusionInputs(t, synth.true_init(drive), {"gps": synth.sigmas(gps_m=1.0)["gps"]},
                        imu=drive.imu, gps=gps)


def test_white_fixes_give_a_small_random_walk_and_wandering_ones_more() -> None:
    """Fixes with white noise only: the estimate is near the search's low end (measured
    0.003, at the bound, and 0.041 for seeds 0 and 1: 40 s of fixes leave the
    log-likelihood flat there). Fixes that also wander 0.3 m/sqrt(s): measured 0.26 and
    0.27."""
    for seed in (0, 1):
        white = estimate_pos_rw(_inputs(0.0, seed), JointParams(), IMU_GPS)
        assert white.pos_rw_m_per_sqrt_s < 0.05
        assert white.at_bound == (seed == 0)
        wander = estimate_pos_rw(_inputs(0.3, seed), JointParams(), IMU_GPS)
        assert wander.pos_rw_m_per_sqrt_s > 0.2
        assert wander.loglik == max(wander.logliks)
        assert len(wander.values_m_per_sqrt_s) == len(wander.logliks) >= 5


def test_the_estimate_is_the_best_of_the_values_it_tried() -> None:
    """The chosen value's log-likelihood is the causal filter's at that value."""
    inputs = _inputs(0.1, seed=2)
    est = estimate_pos_rw(inputs, JointParams(), IMU_GPS)
    causal = JointParams(smoother=Smoother(enabled=False))
    again = run_joint(inputs, with_pos_rw(causal, est.pos_rw_m_per_sqrt_s), IMU_GPS)
    assert again.info["gps_loglik"] == pytest.approx(est.loglik, rel=1e-12)
    rec = est.record()
    assert rec["pos_rw_m_per_sqrt_s"] == est.pos_rw_m_per_sqrt_s and rec["at_bound"] is False


def test_with_pos_rw_sets_the_value_and_ends_the_search() -> None:
    p = with_pos_rw(JointParams(), 0.02)
    assert p.motion.pos_rw_m_per_sqrt_s == 0.02 and not p.motion.estimate_pos_rw
    assert JointParams().motion.estimate_pos_rw


def test_no_gps_is_an_error() -> None:
    with pytest.raises(FusionError, match="position random walk search: .*no GPS"):
        estimate_pos_rw(_inputs(0.0, 0, n=50), JointParams(), frozenset({"imu"}))
