"""The joint filter's VO innovation log-likelihood (``info["vo_loglik"]``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.sigma import SensorSigma
from odofuse.fusion import JointParams, run_joint
from tests.fusion import synth

VI = frozenset({"vision", "imu"})
CAUSAL = dataclasses.replace(JointParams(), smoother=dataclasses.replace(
    JointParams().smoother, enabled=False))


def _loglik(inputs: object, s_t_m: float, s_r_rad: float) -> float:
    sig = SensorSigma(s_t_m, s_r_rad, "manufacturer", "test")
    run = dataclasses.replace(inputs, sigmas={**inputs.sigmas, "vision": sig})  # type: ignore
    return float(run_joint(run, CAUSAL, VI).info["vo_loglik"])


def test_only_a_model_with_vo_has_it() -> None:
    drive = synth.circle_drive(n=60)
    inp = synth.inputs(drive, np.random.default_rng(0))
    info = run_joint(inp, CAUSAL, VI).info
    assert np.isfinite(info["vo_loglik"]) and "gps_loglik" not in info
    assert "vo_loglik" not in run_joint(inp, CAUSAL, frozenset({"imu", "gps"})).info


@pytest.mark.parametrize("seed", range(3))
def test_its_maximum_over_the_rotation_sigma_is_the_vo_noise(seed: int) -> None:
    """A circle drive whose VO steps carry 2 mrad of white rotation noise per axis: over
    rotation sigmas of 0.5-2x that, the log-likelihood peaks at the true one on every seed.
    (Its maximum over the translation sigma lies below the true 20 mm: the filter states a
    translation prediction spread of about 30 mm from its own priors, the tilt's above all,
    so the innovations look smaller than VO's noise plus that; decision 0025.)"""
    drive = synth.circle_drive(n=300)
    inp = synth.inputs(drive, np.random.default_rng(seed), vo_sigma_m=0.02,
                       vo_sigma_rad=0.002)
    factors = (0.5, 0.8, 1.0, 1.25, 2.0)
    ll = [_loglik(inp, 0.02, 0.002 * f) for f in factors]
    assert int(np.argmax(ll)) == factors.index(1.0), ll
