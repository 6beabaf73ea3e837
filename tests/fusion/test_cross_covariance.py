"""Cross-covariances of a filter's and a smoother's errors at two frames, against Monte Carlo."""

from __future__ import annotations

import numpy as np

from odofuse.fusion.cross_covariance import filtered_cross_covariance, smoothed_cross_covariance
from odofuse.fusion.smoother import rts_smoother


def _linear_pass(n_frames: int = 12):
    """A constant-velocity model (position, velocity, a known fixed offset) with position
    fixes on most frames: its gains, transitions and recorded covariances."""
    dt = 0.5
    F = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    Q = np.diag([0.01, 0.04, 0.0])  # the offset is fixed: no variance anywhere
    H = np.array([[1.0, 0.0, 1.0]])
    R = np.array([[0.25]])
    has_fix = np.ones(n_frames, bool)
    has_fix[[3, 4, 8]] = False
    P0 = np.diag([1.0, 0.5, 0.0])
    P_f, P_p, Fs, K = [], [None], [None], []
    P = P0
    for k in range(n_frames):
        if k > 0:
            P = F @ P @ F.T + Q
            P_p.append(P)
            Fs.append(F)
        if has_fix[k]:
            S = H @ P @ H.T + R
            Kk = P @ H.T @ np.linalg.inv(S)
            I_KH = np.eye(3) - Kk @ H
            P = I_KH @ P @ I_KH.T + Kk @ R @ Kk.T
        else:
            Kk = np.zeros((3, 1))
        K.append(Kk)
        P_f.append(P)
    return F, Q, H, R, P0, has_fix, P_f, P_p, Fs, K


def _monte_carlo(n_runs: int = 40000, seed: int = 0):
    F, Q, H, R, P0, has_fix, P_f, P_p, Fs, K = _linear_pass()
    rng = np.random.default_rng(seed)
    n = len(P_f)
    x = rng.multivariate_normal([0.0, 10.0, 0.3], P0, size=n_runs)  # truth
    xh = np.tile([0.0, 10.0, 0.3], (n_runs, 1))  # estimate: the prior mean
    truths, filt, pred = [], [], [None]
    for k in range(n):
        if k > 0:
            x = x @ F.T + rng.multivariate_normal(np.zeros(3), Q, size=n_runs)
            xh = xh @ F.T
            pred.append(xh.copy())
        if has_fix[k]:
            z = x @ H.T + rng.normal(0.0, np.sqrt(R[0, 0]), (n_runs, 1))
            xh = xh + (z - xh @ H.T) @ K[k].T
        truths.append(x.copy())
        filt.append(xh.copy())
    # the smoother's gains do not depend on the data: one pass of rts_smoother gives P_s
    _, P_s = rts_smoother([np.zeros(3)] * n, P_f, [None] + [np.zeros(3)] * (n - 1), P_p, Fs)
    smooth = list(filt)
    for k in range(n - 2, -1, -1):
        act = np.diag(P_p[k + 1]) > 0
        G = np.zeros((3, 3))
        G[:, act] = np.linalg.solve(P_p[k + 1][np.ix_(act, act)],
                                    (P_f[k] @ F.T)[:, act].T).T
        smooth[k] = filt[k] + (smooth[k + 1] - pred[k + 1]) @ G.T
    e_f = np.stack([f - t for f, t in zip(filt, truths)])
    e_s = np.stack([s - t for s, t in zip(smooth, truths)])
    return P_f, P_p, Fs, P_s, e_f, e_s


def _empirical(e: np.ndarray, anchor: int) -> np.ndarray:
    return np.einsum("kri,rj->kij", e, e[anchor]) / e.shape[1]


def test_filtered_and_smoothed_cross_covariances_match_monte_carlo() -> None:
    P_f, P_p, Fs, P_s, e_f, e_s = _monte_carlo()
    idx = [0, 1]
    for anchor in (0, 2):
        got_f = filtered_cross_covariance(P_f, P_p, Fs, idx, anchor)
        got_s = smoothed_cross_covariance(P_f, P_p, Fs, P_s, idx, anchor)
        assert np.isnan(got_f[:anchor]).all() and np.isnan(got_s[:anchor]).all()
        want_f = _empirical(e_f, anchor)[:, :2, :2]
        want_s = _empirical(e_s, anchor)[:, :2, :2]
        # Monte Carlo std of a covariance entry: ~sqrt(2 / 40000) * var = 0.007 * var
        np.testing.assert_allclose(got_f[anchor:], want_f[anchor:], atol=0.02)
        np.testing.assert_allclose(got_s[anchor:], want_s[anchor:], atol=0.02)
        np.testing.assert_allclose(got_f[anchor], np.asarray(P_f[anchor])[:2, :2])
        np.testing.assert_allclose(got_s[anchor], np.asarray(P_s[anchor])[:2, :2], atol=1e-12)
    # the correlation fades along the drive: far frames are nearly independent of frame 0
    got = filtered_cross_covariance(P_f, P_p, Fs, idx, 0)
    assert abs(got[-1, 0, 0]) < 0.2 * abs(got[1, 0, 0])
    # the last smoothed frame is the last filtered one
    np.testing.assert_allclose(smoothed_cross_covariance(P_f, P_p, Fs, P_s, idx, 11)[11],
                               np.asarray(P_f[11])[:2, :2])
