"""The causal track of a model that fuses GPS starts from ``FusionInputs.init_causal``, a
state made from the first ``imu.align_window_s`` of the fixes (decision 0033); the
smoothed track from ``FusionInputs.init``, which saw more of them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.imu import ImuParams, initial_fixes, initial_state
from odofuse.core.types import ImuSamples
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import Smoother
from tests.fusion import synth

IG = frozenset({"imu", "gps"})
NO_SMOOTHER = JointParams(smoother=Smoother(enabled=False))
WINDOW_S = ImuParams().align_window_s


def _with_inits(inputs: FusionInputs) -> FusionInputs:
    """``inputs`` with the pipeline's two initial states: every fix's 15 s fit (``init``) and
    the fit over the first ``imu.align_window_s`` of the fixes (``init_causal``)."""
    imu, gps = inputs.imu, inputs.gps
    assert imu is not None and gps is not None
    params = ImuParams()
    return dataclasses.replace(
        inputs, init=initial_state(imu, params.for_gps_models(), gps=gps),
        init_causal=initial_state(imu, params, gps=initial_fixes(imu, gps, WINDOW_S)))


def _drive(seed: int, n: int = 250) -> FusionInputs:
    drive = synth.circle_drive(n=n)
    return _with_inits(synth.inputs(drive, np.random.default_rng(seed), vo=False,
                                    imu_track=False))


def _head(inputs: FusionInputs, m: int) -> FusionInputs:
    """The first ``m`` frames of ``inputs``: the IMU samples and fixes up to frame m-1."""
    imu, gps = inputs.imu, inputs.gps
    assert imu is not None and gps is not None
    cut = ImuSamples(imu.t_s[:m], imu.accel_mps2[:m], imu.gyro_radps[:m])
    return _with_inits(dataclasses.replace(inputs, t_s=inputs.t_s[:m], imu=cut,
                                           gps=gps.slice(gps.t_s <= inputs.t_s[m - 1] + 1e-9)))


@pytest.mark.parametrize("seed", [0, 1])
def test_the_causal_track_is_the_forward_pass_from_init_causal(seed) -> None:
    """The causal track is the filter's from ``init_causal``, the smoothed one the RTS pass
    from ``init``, and the record says how many seconds of fixes the causal start saw."""
    inputs = _drive(seed)
    res = run_joint(inputs, JointParams(), IG)
    forward = run_joint(dataclasses.replace(inputs, init=inputs.init_causal, init_causal=None),
                        NO_SMOOTHER, IG)
    np.testing.assert_allclose(res.info["T_level_imu_filtered"],
                               forward.trajectory.T_world_body, atol=1e-12, rtol=0)
    np.testing.assert_allclose(res.info["pos_cov_filtered_m2"], forward.pos_cov_m2,
                               atol=1e-12, rtol=0)
    smoothed = run_joint(dataclasses.replace(inputs, init_causal=None), JointParams(), IG)
    np.testing.assert_allclose(res.trajectory.T_world_body, smoothed.trajectory.T_world_body,
                               atol=1e-12, rtol=0)
    assert res.info["causal_init"]["gps_used_s"] <= WINDOW_S + 1e-9
    # without a smoother the output is the causal track
    causal_only = run_joint(inputs, NO_SMOOTHER, IG)
    np.testing.assert_allclose(causal_only.trajectory.T_world_body,
                               forward.trajectory.T_world_body, atol=1e-12, rtol=0)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_causal_track_sees_no_later_fix_past_its_alignment_window(seed) -> None:
    """Frame k of the causal track, k past the first ``imu.align_window_s``, is the same
    whether the drive ends at k or goes on; the track from ``init``, a fit over 15 s of
    fixes, is not."""
    inputs = _drive(seed)
    full = run_joint(inputs, JointParams(), IG).info["T_level_imu_filtered"]
    from_init = run_joint(dataclasses.replace(inputs, init_causal=None), NO_SMOOTHER, IG)
    for m in (80, 140):
        assert inputs.t_s[m - 1] - inputs.t_s[0] > WINDOW_S
        head = _head(inputs, m)
        causal = run_joint(head, JointParams(), IG).info["T_level_imu_filtered"]
        np.testing.assert_allclose(causal, full[:m], atol=1e-9, rtol=0)
        cut_from_init = run_joint(dataclasses.replace(head, init_causal=None), NO_SMOOTHER, IG)
        moved_m = np.linalg.norm(cut_from_init.trajectory.T_world_body[:, :3, 3]
                                 - from_init.trajectory.T_world_body[:m, :3, 3], axis=1)
        assert moved_m.max() > 1e-3
