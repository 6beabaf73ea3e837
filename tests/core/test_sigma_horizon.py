"""A relative sensor's sigma over a horizon: white errors keep it, a steady error grows it."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import chain_relative, make_T, relative_T, so3_exp
from odofuse.core.sigma import (
    calibrate,
    calibrate_on_drives,
    check_horizon_s,
    horizon_steps,
    sigma_from_ground_truth,
    step_errors,
)
from odofuse.core.types import Trajectory
from odofuse.errors import ConfigError, FusionError


def _gt(n: int, rng: np.random.Generator, dt_s: float = 0.1) -> Trajectory:
    """A smooth random drive, ``T_level_imu``, one pose every ``dt_s``."""
    steps = make_T(so3_exp(rng.normal(scale=[0.002, 0.002, 0.03], size=(n - 1, 3))),
                   np.tile([1.0, 0.0, 0.0], (n - 1, 1)) + rng.normal(scale=0.05, size=(n - 1, 3)))
    return Trajectory(np.arange(n) * dt_s, chain_relative(steps), "level", "imu")


def _with_step_errors(gt: Trajectory, dp: np.ndarray, dr: np.ndarray) -> Trajectory:
    """The ground truth's increments with the errors ``dp`` (m) and ``dr`` (rad) per step."""
    d = relative_T(gt.T_world_body)
    est = make_T(d[:, :3, :3] @ so3_exp(dr), d[:, :3, 3] + dp)
    return Trajectory(gt.t_s, chain_relative(est, gt.T_world_body[0]), gt.world, gt.body)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_white_errors_give_the_same_sigma_at_every_horizon(seed: int) -> None:
    rng = np.random.default_rng(seed)
    gt = _gt(6001, rng)
    n = len(gt) - 1
    est = _with_step_errors(gt, rng.normal(scale=0.02, size=(n, 3)),
                            rng.normal(scale=1e-4, size=(n, 3)))
    one = sigma_from_ground_truth(est, gt, "relative")
    for horizon_s in (1.0, 2.0):
        over = sigma_from_ground_truth(est, gt, "relative", horizon_s=horizon_s)
        # a rotation error turns the later steps' translations too: the position figure
        # grows a little (0.05 m steps, 1e-4 rad a step), the rotation one does not
        assert over.orientation_rad == pytest.approx(one.orientation_rad, rel=0.08)
        assert over.position_m == pytest.approx(one.position_m, rel=0.08)
        assert f"over {round(horizon_s / 0.1)} steps" in over.detail


def test_a_steady_rotation_error_grows_with_the_root_of_the_horizon() -> None:
    rng = np.random.default_rng(3)
    gt = _gt(401, rng)
    n = len(gt) - 1
    drift = np.tile([0.0, 0.0, 2e-4], (n, 1))  # a heading drift of 2e-4 rad a step
    est = _with_step_errors(gt, np.zeros((n, 3)), drift)
    _, e1 = step_errors(est, gt, "relative")
    _, e20 = step_errors(est, gt, "relative", steps=20)
    assert e1.shape == (n, 3) and e20.shape == (n - 19, 3)
    np.testing.assert_allclose(e1[:, 2], 2e-4, rtol=1e-6)
    # 20 steps of 2e-4 rad, divided by sqrt(20)
    np.testing.assert_allclose(e20[:, 2], 20 * 2e-4 / np.sqrt(20), rtol=1e-3)
    one = sigma_from_ground_truth(est, gt, "relative")
    two_s = sigma_from_ground_truth(est, gt, "relative", horizon_s=2.0)
    assert two_s.orientation_rad / one.orientation_rad == pytest.approx(np.sqrt(20), rel=1e-3)


def test_the_horizon_counts_steps_on_each_tracks_own_clock() -> None:
    rng = np.random.default_rng(4)
    fast, slow = _gt(801, rng, dt_s=0.1), _gt(401, rng, dt_s=0.2)
    assert horizon_steps(fast.t_s, 2.0) == 20 and horizon_steps(slow.t_s, 2.0) == 10
    assert horizon_steps(fast.t_s, 0.0) == 1 and horizon_steps(fast.t_s, 0.01) == 1
    assert horizon_steps(fast.t_s[:12], 2.0) == 10  # at most N - 2: two increments left
    drift = 3e-4
    pairs = []
    for gt in (fast, slow):
        n = len(gt) - 1
        pairs.append((_with_step_errors(gt, np.zeros((n, 3)),
                                        np.tile([0.0, 0.0, drift], (n, 1))), gt))
    s = calibrate(pairs, "relative", names=["fast", "slow"], horizon_s=2.0)
    e = np.concatenate([np.full(800 - 19, 20 * drift / np.sqrt(20)),
                        np.full(400 - 9, 10 * drift / np.sqrt(10))])
    # pooled per axis over three axes, the drift on one
    assert s.orientation_rad == pytest.approx(np.sqrt(np.mean(e**2) / 3), rel=1e-3)


def test_calibrate_on_drives_takes_the_horizon_of_the_sensor_named() -> None:
    rng = np.random.default_rng(5)
    gt = _gt(301, rng)
    n = len(gt) - 1
    est = _with_step_errors(gt, np.zeros((n, 3)), np.tile([0.0, 0.0, 1e-4], (n, 1)))
    tracks = {"a": {"vision": (est, gt, "relative"), "imu": (est, gt, "relative")}}
    out = calibrate_on_drives(tracks, "b", horizons_s={"vision": 1.0})
    assert out["vision"].orientation_rad == pytest.approx(
        np.sqrt(10) * out["imu"].orientation_rad, rel=1e-3)
    assert "over 10 steps" in out["vision"].detail and "steps" not in out["imu"].detail


def test_an_absolute_sensor_has_no_horizon() -> None:
    rng = np.random.default_rng(6)
    gt = _gt(200, rng)
    T = gt.T_world_body.copy()
    T[:, :3, 3] += rng.normal(scale=1.5, size=(len(gt), 3))
    est = Trajectory(gt.t_s, T, gt.world, gt.body)
    assert sigma_from_ground_truth(est, gt, "absolute", horizon_s=5.0) == \
        sigma_from_ground_truth(est, gt, "absolute")


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "two", None, True])
def test_a_bad_horizon_names_its_key(bad) -> None:
    with pytest.raises(ConfigError, match="sigma.vision_horizon_s"):
        check_horizon_s(bad)
    rng = np.random.default_rng(7)
    gt = _gt(30, rng)
    with pytest.raises(ConfigError, match="sigma.vision_horizon_s"):
        sigma_from_ground_truth(gt, gt, "relative", horizon_s=bad)


def test_too_few_poses_for_the_steps() -> None:
    rng = np.random.default_rng(8)
    gt = _gt(5, rng)
    with pytest.raises(FusionError, match="over 5 steps"):
        step_errors(gt, gt, "relative", steps=5)
    with pytest.raises(FusionError, match="steps must be >= 1"):
        step_errors(gt, gt, "relative", steps=0)
