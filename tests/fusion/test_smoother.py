"""The public RTS smoother against filterpy's on a linear model (seeded)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from odofuse.fusion.smoother import rts_smoother


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rts_smoother_equals_filterpy_on_a_linear_model(seed: int) -> None:
    rng = np.random.default_rng(seed)
    dt, n = 0.1, 80
    F = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    Q = np.diag([1e-4, 1e-3, 1e-2]) * (1 + rng.random())
    H = np.array([[1.0, 0.0, 0.0]])
    R = np.array([[0.25]])
    x_true = np.zeros(3)
    zs = []
    for _ in range(n):
        x_true = F @ x_true + rng.multivariate_normal(np.zeros(3), Q)
        zs.append(H @ x_true + rng.normal(0.0, 0.5, 1))
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.F, kf.Q, kf.H, kf.R = F, Q, H, R
    kf.x, kf.P = np.zeros(3), np.eye(3)
    Xs, Ps, x_p, P_p = [], [], [None], [None]
    for k, z in enumerate(zs):
        if k > 0:
            kf.predict()
            x_p.append(kf.x.copy())
            P_p.append(kf.P.copy())
        kf.update(z)
        Xs.append(kf.x.copy())
        Ps.append(kf.P.copy())
    ref_x, ref_P, _, _ = kf.rts_smoother(np.array(Xs), np.array(Ps), [F] * n, [Q] * n)
    x_s, P_s = rts_smoother(Xs, Ps, x_p, P_p, [F] * n)
    np.testing.assert_allclose(np.array(x_s), ref_x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(P_s), ref_P, rtol=0, atol=1e-9)
    # smoothing helps: the smoothed track is closer to the measurements' truth on average
    assert np.trace(np.mean(P_s, axis=0)) < np.trace(np.mean(Ps, axis=0))


def test_fixed_state_gets_no_correction() -> None:
    F = np.eye(2)
    P = [np.diag([1.0, 0.0])] * 3
    x_f = [np.array([0.0, 5.0]), np.array([1.0, 5.0]), np.array([2.0, 5.0])]
    P_p = [None, np.diag([2.0, 0.0]), np.diag([2.0, 0.0])]
    x_s, _ = rts_smoother(x_f, P, x_f, P_p, [F] * 3)
    assert all(x[1] == 5.0 for x in x_s)
