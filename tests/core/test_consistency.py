"""NEES and 3-sigma coverage; covariances moved to another frame, body point and anchor."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.consistency import (
    CHI2_3DOF_3SIGMA_COVERAGE,
    PositionCovariance,
    anchored_covariance,
    consistency_figures,
    lever_arm_covariance,
    nees,
    output_covariance,
    position_consistency,
    rotate_covariance,
)
from odofuse.core.geometry import make_T, rot_z, so3_exp
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError


def _random_spd(rng: np.random.Generator, n: int, d: int = 3) -> np.ndarray:
    A = rng.standard_normal((n, d, d)) * rng.uniform(0.05, 2.0, (n, 1, 1))
    return A @ np.swapaxes(A, -1, -2) + 1e-3 * np.eye(d)


def _draw(rng: np.random.Generator, C: np.ndarray) -> np.ndarray:
    L = np.linalg.cholesky(C)
    return np.einsum("nij,nj->ni", L, rng.standard_normal(C.shape[:2]))


def test_gaussian_errors_give_nees_3_and_coverage_0971() -> None:
    rng = np.random.default_rng(0)
    n = 20000
    C = _random_spd(rng, n)
    pc = position_consistency(_draw(rng, C), C)
    assert pc.n_frames == n
    # mean of chi2_3 over n frames: std sqrt(6 / n) = 0.017
    assert abs(pc.nees_mean - 3.0) < 0.07
    # binomial std sqrt(p (1 - p) / n) = 0.0012
    assert abs(pc.coverage_3sigma - CHI2_3DOF_3SIGMA_COVERAGE) < 0.005
    from scipy.stats import chi2

    assert CHI2_3DOF_3SIGMA_COVERAGE == pytest.approx(chi2.cdf(9.0, 3), rel=1e-12)


def test_a_wrong_covariance_shows() -> None:
    rng = np.random.default_rng(1)
    C = _random_spd(rng, 5000)
    e = _draw(rng, C)
    wide, tight = position_consistency(e, 4.0 * C), position_consistency(e, 0.25 * C)
    assert abs(wide.nees_mean - 0.75) < 0.05 and wide.coverage_3sigma > 0.999
    assert abs(tight.nees_mean - 12.0) < 0.7 and tight.coverage_3sigma < 0.6


def test_nees_matches_the_inverse_and_survives_a_change_of_frame() -> None:
    rng = np.random.default_rng(2)
    C = _random_spd(rng, 50)
    e = _draw(rng, C)
    ref = np.einsum("ni,nij,nj->n", e, np.linalg.inv(C), e)
    np.testing.assert_allclose(nees(e, C), ref, rtol=1e-9)
    R = so3_exp(np.array([0.3, -1.2, 2.0]))
    np.testing.assert_allclose(nees(e @ R.T, rotate_covariance(R, C)), ref, rtol=1e-9)
    # one rotation per frame too
    Rs = so3_exp(rng.standard_normal((50, 3)))
    np.testing.assert_allclose(nees(np.einsum("nij,nj->ni", Rs, e), rotate_covariance(Rs, C)),
                               ref, rtol=1e-9)


def test_singular_covariances_and_frames_without_truth() -> None:
    C = np.diag([1.0, 4.0, 0.0])[None].repeat(5, axis=0)
    C[3] = 0.0
    e = np.array([[1.0, 2.0, 0.0],   # nothing along the exact axis: 1 + 1
                  [0.0, 0.0, 0.1],   # along the axis the filter says is exact
                  [np.nan, 0.0, 0.0],  # no truth
                  [0.0, 0.0, 0.0],   # C = 0, no error
                  [3.0, 0.0, 0.0]])
    d2 = nees(e, C)
    assert d2[0] == pytest.approx(2.0) and d2[1] == np.inf and np.isnan(d2[2])
    assert d2[3] == 0.0 and d2[4] == pytest.approx(9.0)
    pc = position_consistency(e, C)
    assert pc.n_frames == 4 and pc.nees_mean == np.inf
    assert pc.coverage_3sigma == pytest.approx(3 / 4)  # NEES 9 is on the ellipsoid: inside
    empty = position_consistency(np.full((2, 3), np.nan), C[:2])
    assert empty.n_frames == 0 and np.isnan(empty.nees_mean)
    with pytest.raises(ValueError, match="nees"):
        nees(e, C[:, :2, :2])


def _pos_att_samples(rng: np.random.Generator, n: int) -> np.ndarray:
    """A (6, 6) covariance of small position (m) and attitude (rad) errors, correlated."""
    A = rng.standard_normal((6, 6)) * np.r_[np.full(3, 0.05), np.full(3, 0.01)][:, None]
    return A @ A.T


def test_lever_arm_covariance_matches_monte_carlo() -> None:
    rng = np.random.default_rng(3)
    P = _pos_att_samples(rng, 6)
    R = so3_exp(np.array([0.1, -0.05, 1.3]))
    t = np.array([0.8, -0.3, 1.1])
    x = rng.multivariate_normal(np.zeros(6), P, size=200000)
    # the exact error of the point p + R t under R_true = exp(dtheta) R
    err = x[:, :3] + np.einsum("nij,j->ni", so3_exp(x[:, 3:]) @ R, t) - R @ t
    C = lever_arm_covariance(P[None], R[None], t)[0]
    np.testing.assert_allclose(C, np.cov(err.T), rtol=0.03, atol=2e-5)
    assert np.trace(C) > np.trace(P[:3, :3]) * 0.5  # the attitude term is in it
    np.testing.assert_allclose(lever_arm_covariance(P[None], R[None], np.zeros(3))[0],
                               P[:3, :3])


def test_anchored_covariance_matches_monte_carlo() -> None:
    """The error of a track moved rigidly onto the truth at its anchor pose, drawn from a
    joint Gaussian of the anchor's and a later frame's errors, against the formula."""
    rng = np.random.default_rng(4)
    R = so3_exp(np.array([[0.02, -0.01, 0.3], [0.01, 0.03, 0.9]]))  # anchor, frame k
    p = np.array([[0.0, 0.0, 0.0], [25.0, 8.0, 0.5]])
    t = np.array([1.1, -0.3, 0.7])  # the scored point (cam0) in the body
    R_X = so3_exp(np.array([-1.2, 1.2, -1.2]))  # its orientation in the body
    A = rng.standard_normal((12, 12)) * np.tile(np.r_[np.full(3, 0.05), np.full(3, 0.004)],
                                                2)[:, None]
    S = A @ A.T  # joint covariance of [x_a, x_k]
    P = np.stack([S[:6, :6], S[6:, 6:]])
    X = np.stack([S[:6, :6], S[6:, :6]])  # Cov(x_a, x_a), Cov(x_k, x_a)
    x = rng.multivariate_normal(np.zeros(12), S, size=200000)

    def anchored(Rs: np.ndarray, ps: np.ndarray) -> np.ndarray:
        q = ps + np.einsum("...ij,j->...i", Rs, t)
        Rc_a = Rs[..., 0, :, :] @ R_X
        return np.einsum("...ji,...j->...i", Rc_a, q[..., 1, :] - q[..., 0, :])

    est = anchored(R, p)
    R_true = np.stack([so3_exp(x[:, 3:6]) @ R[0], so3_exp(x[:, 9:12]) @ R[1]], axis=1)
    p_true = p + np.stack([x[:, :3], x[:, 6:9]], axis=1)
    err = est - anchored(R_true, p_true)
    C = anchored_covariance(P, X, R, p, t, anchor=0)
    np.testing.assert_allclose(C[0], 0.0, atol=1e-15)
    got = rotate_covariance((R[0] @ R_X).T, C[1])
    # Monte Carlo std of an entry: about sqrt(2 / 200000) * 0.17 = 5e-4 m^2
    np.testing.assert_allclose(got, np.cov(err.T), rtol=0.02, atol=1.5e-3)
    # leaving out the cross term (independent frames) is a different covariance
    loose = rotate_covariance((R[0] @ R_X).T, anchored_covariance(P, 0 * X, R, p, t)[1])
    assert not np.allclose(loose, got, rtol=0.2)


def test_anchored_covariance_takes_the_anchor_covariance_of_each_frame() -> None:
    """A per-frame anchor covariance (the anchor as a fixed-point smoother re-estimates it)
    is frame k's ``P_a``: each frame's covariance is the one-anchor formula with it."""
    rng = np.random.default_rng(5)
    n = 4
    R = so3_exp(rng.normal(0.0, 0.3, (n, 3)))
    p = rng.normal(0.0, 10.0, (n, 3))
    t = np.array([1.1, -0.3, 0.7])
    A = rng.standard_normal((n, 6, 6)) * 0.05
    P = A @ np.swapaxes(A, 1, 2)
    X = rng.standard_normal((n, 6, 6)) * 1e-3
    B = rng.standard_normal((n, 6, 6)) * 0.05
    P_a = B @ np.swapaxes(B, 1, 2)
    C = anchored_covariance(P, X, R, p, t, anchor=0, anchor_cov_pos_att=P_a)
    for k in range(1, n):
        one = P.copy()
        one[0] = P_a[k]
        np.testing.assert_allclose(C[k], anchored_covariance(one, X, R, p, t, anchor=0)[k],
                                   rtol=1e-12, atol=1e-15)
    assert not np.allclose(C[1:], anchored_covariance(P, X, R, p, t, anchor=0)[1:])


def _tracks() -> tuple[Trajectory, Trajectory, np.ndarray, np.ndarray]:
    t = np.arange(5) * 0.1
    T_level_imu = make_T(rot_z(np.linspace(0, 0.4, 5)), np.c_[np.arange(5.0), np.zeros((5, 2))])
    level = Trajectory(t, T_level_imu, "level", "imu")
    X = make_T(so3_exp(np.array([-1.2, 1.2, -1.2])), np.array([0.3, -0.7, 1.1]))  # imu->cam0
    W = make_T(so3_exp(np.array([0.2, 0.1, -0.4])), np.array([5.0, -2.0, 1.0]))
    out = Trajectory(t, W @ T_level_imu @ X, "cam0_first", "cam0")
    return level, out, X, W


def test_output_covariance_turns_and_moves_the_covariance() -> None:
    level, out, X, W = _tracks()
    rng = np.random.default_rng(5)
    P = np.stack([_pos_att_samples(rng, 6) for _ in range(5)])
    pc = output_covariance(level, out, X, P, None)
    expect = rotate_covariance(W[:3, :3], lever_arm_covariance(P, level.R_world_body, X[:3, 3]))
    np.testing.assert_allclose(pc.cov_m2, expect, atol=1e-15)
    assert (pc.world, pc.body, pc.anchor_t_s) == ("cam0_first", "cam0", None)
    cross = 0.5 * P
    anchored = output_covariance(level, out, X, P, None, anchor=2, cross_pos_att=cross)
    assert anchored.anchor_t_s == pytest.approx(0.2)
    np.testing.assert_allclose(anchored.cov_m2, rotate_covariance(W[:3, :3], anchored_covariance(
        P, cross, level.R_world_body, level.p_world_m, X[:3, 3], 2)), atol=1e-15)
    # an anchored track without the cross-covariances has no known covariance
    assert output_covariance(level, out, X, P, None, anchor=2) is None
    assert output_covariance(level, out, X, None, P[:, :3, :3], anchor=0, cross_pos_att=cross) \
        is None
    # a position covariance alone: no lever-arm term
    only = output_covariance(level, out, X, None, P[:, :3, :3])
    np.testing.assert_allclose(only.cov_m2, rotate_covariance(W[:3, :3], P[:, :3, :3]))
    with pytest.raises(OdofuseError, match="no covariance"):
        output_covariance(level, out, X, None, None)


def test_consistency_figures_pair_by_time_and_skip_frames_without_truth() -> None:
    level, out, X, W = _tracks()
    cov = output_covariance(level, out, X, np.repeat((np.eye(6) * 0.01)[None], 5, 0), None)
    err = np.array([[0.0, 0.0, 0.1], [0.5, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]])
    keep = [0, 1, 3, 4]  # frame 2 has no truth
    T_gt = out.T_world_body[keep].copy()
    T_gt[:, :3, 3] -= err
    gt = Trajectory(out.t_s[keep], T_gt, "cam0_first", "cam0")
    fig = consistency_figures(out, cov, gt, 0.02)
    d2 = nees(err, cov.cov_m2[keep])
    assert fig["nees_pos_mean"] == pytest.approx(float(np.mean(d2)))
    assert fig["pos_3sigma_coverage"] == pytest.approx(float(np.mean(d2 <= 9.0)))
    assert 0.0 < fig["pos_3sigma_coverage"] < 1.0
    from odofuse.core.consistency_support import effective_frames, whitened_errors

    assert fig["nees_pos_n_eff"] == pytest.approx(
        effective_frames(whitened_errors(err, cov.cov_m2[keep])))
    assert 1.0 <= fig["nees_pos_n_eff"] <= 4.0
    # an anchored track: its anchor (zero error and covariance by construction) is left out
    rel = PositionCovariance(cov.t_s, cov.cov_m2, cov.world, cov.body, float(out.t_s[1]))
    fig = consistency_figures(out, rel, gt, 0.02)
    assert fig["nees_pos_mean"] == pytest.approx(float(np.mean(d2[[0, 2, 3]])))
    with pytest.raises(OdofuseError, match="times"):
        consistency_figures(out.slice(slice(0, 4)), cov, gt, 0.02)
