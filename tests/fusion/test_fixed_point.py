"""The fixed-point smoother of the anchor pose (odofuse.fusion.fixed_point) and the causal
track of the joint filter without GPS, which is written relative to it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odofuse.core.geometry import inv_T, make_T, so3_exp, so3_log
from odofuse.core.imu import InitialState
from odofuse.core.types import ImuSamples
from odofuse.errors import ConfigError
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.fixed_point import FixedPointPose
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import Smoother, VoUpdate
from tests.fusion import synth

VI = frozenset({"imu", "vision"})
# the VO alignment reads 5 s ahead of the first frame; without it the start is the tilted guess
NO_ALIGN = JointParams(vo=VoUpdate(align_window_s=0.0))
NO_FIXED_POINT = dataclasses.replace(NO_ALIGN, smoother=Smoother(fixed_point=False))
EVERY_FRAME = dataclasses.replace(NO_ALIGN, smoother=Smoother(fixed_point_window_s=None))


def _tilted_inputs(seed: int, n: int = 300, tilt_deg: float = 1.0) -> FusionInputs:
    """The circle drive with noisy VO, started from a state pitched ``tilt_deg`` off the
    truth, with a roll/pitch std that says so."""
    drive = synth.circle_drive(n=n)
    inputs = synth.inputs(drive, np.random.default_rng(seed), vo_sigma_m=0.01,
                          vo_sigma_rad=1e-4, imu_track=False)
    init = synth.true_init(drive)
    R = init.R_level_imu @ so3_exp(np.array([0.0, np.radians(tilt_deg), 0.0]))
    tilted = InitialState(init.p_level_m, init.v_level_mps, R, "ground_truth", "test",
                          rollpitch_sigma_rad=np.radians(2.0 * tilt_deg))
    return dataclasses.replace(inputs, init=tilted)


def _head(inputs: FusionInputs, m: int) -> FusionInputs:
    """The first ``m`` frames of ``inputs`` (IMU, VO, no GPS)."""
    imu = inputs.imu
    assert imu is not None and inputs.vo_T_prev_curr is not None
    return dataclasses.replace(
        inputs, t_s=inputs.t_s[:m], imu=ImuSamples(imu.t_s[:m], imu.accel_mps2[:m],
                                                   imu.gyro_radps[:m]),
        vo_T_prev_curr=inputs.vo_T_prev_curr[:m - 1], vo_failed=inputs.vo_failed[:m - 1],
        gps=None, imu_track=None)


def _anchored_error_m(T: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(N,) position error of a track moved onto the truth at its first pose."""
    moved = truth[0] @ inv_T(T[0]) @ T
    return np.linalg.norm(moved[:, :3, 3] - truth[:, :3, 3], axis=1)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_causal_track_uses_no_later_frame(seed) -> None:
    """Frame k of the causal track is the same whether the run ends at k or goes on."""
    inputs = _tilted_inputs(seed, n=200)
    full = run_joint(inputs, JointParams(), VI).info["T_level_imu_filtered"]
    for m in (60, 130):
        head = run_joint(_head(inputs, m), JointParams(), VI).info["T_level_imu_filtered"]
        np.testing.assert_allclose(head, full[:m], atol=1e-9, rtol=0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_anchor_estimate_is_the_smoothed_first_pose(seed) -> None:
    """Given frames 0..m-1, the fixed-point estimate of frame 0 and its covariance are the
    RTS smoother's over the same frames (to the linearisation)."""
    inputs = _tilted_inputs(seed, n=150)
    m = 150
    res = run_joint(_head(inputs, m), EVERY_FRAME, VI)
    assert res.info["fixed_point_anchor"] == 0
    fp = res.info["T_level_imu_anchor_filtered"][m - 1]
    smoothed = res.trajectory.T_world_body[0]
    np.testing.assert_allclose(fp[:3, 3], smoothed[:3, 3], atol=1e-3)
    assert np.linalg.norm(so3_log(fp[:3, :3] @ smoothed[:3, :3].T)) < 1e-5
    P_fp = res.info["pos_att_anchor_cov_filtered"][m - 1]
    np.testing.assert_allclose(P_fp, res.pos_att_cov[0], rtol=1e-3, atol=1e-9)
    # the first frame's tilt, 1 deg off, is found (the smoothed estimate's is)
    truth = synth.circle_drive(n=m).truth.T_world_body
    tilt0 = np.linalg.norm(so3_log(res.info["T_level_imu_filtered"][0][:3, :3]
                                   @ truth[0][:3, :3].T))
    tilt_fp = np.linalg.norm(so3_log(fp[:3, :3] @ truth[0][:3, :3].T))
    assert np.degrees(tilt0) > 0.85 and np.degrees(tilt_fp) < 0.08


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_corrected_initial_tilt_does_not_turn_the_causal_track(seed) -> None:
    """Started 1 deg pitched: the causal track relative to its first pose as re-estimated
    from every frame is as good as the smoothed one, and over the default 10 s window within
    1.6x of it; relative to the first pose as first estimated it carries the tilt the filter
    corrects later."""
    inputs = _tilted_inputs(seed)
    truth = synth.circle_drive(n=300).truth.T_world_body
    res = run_joint(inputs, EVERY_FRAME, VI)
    rms = [float(np.sqrt(np.mean(_anchored_error_m(T, truth) ** 2))) for T in (
        res.info["T_level_imu_filtered"], res.trajectory.T_world_body,
        run_joint(inputs, NO_ALIGN, VI).info["T_level_imu_filtered"],
        run_joint(inputs, NO_FIXED_POINT, VI).info["T_level_imu_filtered"])]
    every, smoothed, window, plain = rms
    assert every < 1.1 * smoothed
    assert window < 1.6 * smoothed
    assert plain > 1.7 * max(every, window)


def test_the_anchor_is_corrected_over_its_window_only() -> None:
    """``smoother.fixed_point_window_s``: the anchor's estimate and covariance change over
    the window and stay from its end on; the cross-covariance goes on following the filter."""
    inputs = _tilted_inputs(0, n=200)
    params = dataclasses.replace(NO_ALIGN, smoother=Smoother(fixed_point_window_s=5.0))
    res = run_joint(inputs, params, VI)
    A, P_a = res.info["T_level_imu_anchor_filtered"], res.info["pos_att_anchor_cov_filtered"]
    t = inputs.t_s - inputs.t_s[0]
    end = int(np.argmax(t >= 5.0))
    assert not np.allclose(A[end], A[0]) and not np.allclose(P_a[end], P_a[0])
    np.testing.assert_array_equal(A[end:], np.broadcast_to(A[end], A[end:].shape))
    np.testing.assert_array_equal(P_a[end:], np.broadcast_to(P_a[end], P_a[end:].shape))
    X = res.info["pos_att_cross_filtered"][0]
    assert not np.allclose(X[end + 50], X[end])
    # over the window the causal track is the every-frame one's
    every = run_joint(inputs, EVERY_FRAME, VI).info["T_level_imu_filtered"]
    np.testing.assert_allclose(res.info["T_level_imu_filtered"][:end + 1], every[:end + 1],
                               atol=1e-12)


def test_without_the_smoother_the_output_is_the_anchored_causal_track() -> None:
    inputs = _tilted_inputs(0, n=120)
    params = dataclasses.replace(NO_ALIGN, smoother=Smoother(enabled=False))
    res = run_joint(inputs, params, VI)
    assert res.info["smoothed"] is False
    np.testing.assert_array_equal(res.trajectory.T_world_body,
                                  res.info["T_level_imu_filtered"])
    assert res.anchor_cross_covariance(0).shape == (120, 6, 6)
    np.testing.assert_array_equal(res.anchor_covariance(0),
                                  res.info["pos_att_anchor_cov_filtered"])


def test_with_gps_the_causal_track_is_the_filter_state() -> None:
    drive = synth.circle_drive(n=120)
    inputs = synth.inputs(drive, np.random.default_rng(0))
    res = run_joint(inputs, JointParams(), frozenset({"imu", "vision", "gps"}))
    assert "fixed_point_anchor" not in res.info
    assert res.anchor_covariance(0, causal=True) is None


def test_the_fixed_point_pose_is_immutable_and_checks_its_indexes() -> None:
    P = np.diag(np.arange(1.0, 10.0))
    fp = FixedPointPose.start(np.zeros(3), np.eye(3), P, np.array([0, 1, 2, 6, 7, 8]))
    np.testing.assert_array_equal(fp.P_aa, np.diag([1.0, 2, 3, 7, 8, 9]))
    F = np.eye(9)
    F[0, 3] = 0.1
    moved = fp.propagated(F)
    assert moved is not fp and np.array_equal(fp.C, P[[0, 1, 2, 6, 7, 8]])
    # a direct measurement of the anchor's position corrects it by the Kalman gain
    H = np.zeros((1, 9))
    H[0, 0] = 1.0
    S = H @ P @ H.T + 1.0
    K = P @ H.T / S
    up = fp.updated(np.array([2.0]), H, S, K)
    np.testing.assert_allclose(up.p_level_m, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(up.P_aa[0, 0], 0.5)
    np.testing.assert_allclose(up.T_level_imu, make_T(np.eye(3), np.array([1.0, 0, 0])))
    with pytest.raises(ValueError, match="6 indexes"):
        FixedPointPose.start(np.zeros(3), np.eye(3), P, np.arange(5))


@pytest.mark.parametrize("window", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_window_names_its_key(window) -> None:
    with pytest.raises(ConfigError, match=r"fusion\.joint\.smoother\.fixed_point_window_s"):
        Smoother(fixed_point_window_s=window)
