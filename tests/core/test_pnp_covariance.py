"""Tests of odofuse.core.pnp_covariance: the PnP Jacobian and the pose covariance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from odofuse.core.pnp_covariance import pnp_covariance, pnp_jacobian, robust_sigma_px

K = np.array([[718.0, 0.0, 607.0], [0.0, 718.0, 185.0], [0.0, 0.0, 1.0]])


def _T(rotvec: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def _scene(rng: np.random.Generator, m: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """A forward step with a small turn and ``m`` points 4-40 m ahead of the previous camera."""
    T_pc = _T(np.array([0.002, -0.01, 0.001]), np.array([0.03, -0.01, 1.0]))
    z = rng.uniform(4.0, 40.0, m)
    P = np.c_[rng.uniform(-0.6, 0.6, m) * z, rng.uniform(-0.2, 0.25, m) * z, z]
    return T_pc, P


def _project(T_pc: np.ndarray, P: np.ndarray) -> np.ndarray:
    X = (P - T_pc[:3, 3]) @ T_pc[:3, :3]
    uv = X @ K.T
    return uv[:, :2] / uv[:, 2:3]


def _perturbed(T_pc: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``[R exp(phi), t + dt]`` for ``xi = [dt, phi]``."""
    out = T_pc.copy()
    out[:3, :3] = T_pc[:3, :3] @ Rotation.from_rotvec(xi[3:]).as_matrix()
    out[:3, 3] = T_pc[:3, 3] + xi[:3]
    return out


def test_jacobian_matches_finite_differences() -> None:
    """Each column of the Jacobian is the central difference of the pixels along that
    component of ``[dt, phi]`` (translation added, rotation right-multiplied)."""
    T_pc, P = _scene(np.random.default_rng(1), 20)
    J = pnp_jacobian(T_pc, P, K)
    h = 1e-6
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        fd = (_project(_perturbed(T_pc, e), P) - _project(_perturbed(T_pc, -e), P)) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd.reshape(-1), rtol=1e-5, atol=1e-3)


def test_covariance_matches_monte_carlo() -> None:
    """The covariance of ``[dt, phi]`` of nonlinear least-squares PnP solutions over pixel
    noise of 0.7 px (solved in OpenCV's ``T_curr_prev`` parameters, then inverted) matches
    ``s^2 (J^T J)^-1``, cross terms included, within the Monte Carlo error."""
    rng = np.random.default_rng(7)
    T_pc, P = _scene(rng)
    uv0 = _project(T_pc, P)
    T_cp = np.linalg.inv(T_pc)
    x0 = np.r_[Rotation.from_matrix(T_cp[:3, :3]).as_rotvec(), T_cp[:3, 3]]
    sigma_px = 0.7

    def residual(x: np.ndarray, uv: np.ndarray) -> np.ndarray:
        X = P @ Rotation.from_rotvec(x[:3]).as_matrix().T + x[3:]
        p = X @ K.T
        return (p[:, :2] / p[:, 2:3] - uv).reshape(-1)

    errs, covs = [], []
    for _ in range(400):
        uv = uv0 + rng.normal(0.0, sigma_px, uv0.shape)
        x = least_squares(residual, x0, args=(uv,), xtol=1e-12, ftol=1e-12).x
        T_est = np.linalg.inv(_T(x[:3], x[3:]))
        dt = T_est[:3, 3] - T_pc[:3, 3]
        phi = Rotation.from_matrix(T_pc[:3, :3].T @ T_est[:3, :3]).as_rotvec()
        errs.append(np.r_[dt, phi])
        covs.append(pnp_covariance(T_est, P, uv, K, min_sigma_px=0.0))
    e = np.array(errs)
    C_mc = e.T @ e / len(e)
    C = np.mean(covs, axis=0)
    sd = np.sqrt(np.diag(C))
    np.testing.assert_allclose(np.sqrt(np.diag(C_mc)), sd, rtol=0.15)
    corr_mc = C_mc / np.outer(np.sqrt(np.diag(C_mc)), np.sqrt(np.diag(C_mc)))
    corr = C / np.outer(sd, sd)
    np.testing.assert_allclose(corr_mc, corr, atol=0.12)
    # the scene couples yaw with the lateral translation: the cross term is not negligible
    assert abs(corr[0, 4]) > 0.3


def test_robust_sigma_ignores_outliers() -> None:
    """The MAD-based std of normal residuals with 10 % gross outliers is near the inliers'."""
    rng = np.random.default_rng(3)
    r = rng.normal(0.0, 0.5, 2000)
    r[:200] = 50.0
    assert robust_sigma_px(r) == pytest.approx(0.5, rel=0.2)


def test_degenerate_inputs_give_nan() -> None:
    """Too few points, or a point behind the current camera, give an all-NaN covariance."""
    T_pc, P = _scene(np.random.default_rng(2), 10)
    uv = _project(T_pc, P)
    assert np.isnan(pnp_covariance(T_pc, P[:3], uv[:3], K)).all()
    P_behind = P.copy()
    P_behind[0, 2] = -5.0
    assert np.isnan(pnp_covariance(T_pc, P_behind, uv, K)).all()
    C = pnp_covariance(T_pc, P, uv, K)
    assert np.all(np.isfinite(C)) and np.all(np.linalg.eigvalsh(C) > 0)
