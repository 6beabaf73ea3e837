"""Seeded property tests of :func:`odofuse.core.geometry.interpolate_poses`."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from odofuse.core.geometry import interpolate_poses, make_T, nearest_rotation, so3_exp


def _screw(rng: np.random.Generator) -> Callable[[np.ndarray], np.ndarray]:
    """A constant-velocity motion drawn from ``rng``: ``poses(t_s)`` gives its (N, 4, 4)
    poses, rotation R0 exp(w t) and position p0 + v t."""
    R0 = so3_exp(rng.normal(size=3))
    w, p0, v = rng.normal(size=3) * 0.5, rng.normal(size=3) * 10, rng.normal(size=3) * 5
    return lambda t_s: make_T(R0 @ so3_exp(t_s[:, None] * w), p0 + t_s[:, None] * v)


@pytest.mark.parametrize("seed", range(5))
def test_constant_velocity_motion_is_reproduced(seed: int) -> None:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.15, size=20))
    poses = _screw(rng)
    # inside the samples, beyond both ends, and at the samples themselves
    tq = np.concatenate([rng.uniform(t[0], t[-1], 30), [t[0] - 0.004, t[-1] + 0.004], t])
    np.testing.assert_allclose(interpolate_poses(t, poses(t), tq), poses(tq), atol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_between_two_samples_the_rotation_is_the_geodesic_midpoint(seed: int) -> None:
    rng = np.random.default_rng(seed)
    Ra, Rb = so3_exp(rng.normal(size=3)), so3_exp(rng.normal(size=3))
    T = make_T(np.stack([Ra, Rb]), rng.normal(size=(2, 3)))
    mid = interpolate_poses(np.array([0.0, 1.0]), T, np.array([0.5]))[0]
    # the midpoint is equally far (in angle) from both ends
    ang = [np.degrees(np.arccos(np.clip((np.trace(R.T @ mid[:3, :3]) - 1) / 2, -1, 1)))
           for R in (Ra, Rb)]
    assert ang[0] == pytest.approx(ang[1], abs=1e-9)
    np.testing.assert_allclose(mid[:3, 3], T[:, :3, 3].mean(axis=0), atol=1e-12)


def test_bad_input_is_refused() -> None:
    T = np.tile(np.eye(4), (3, 1, 1))
    with pytest.raises(ValueError, match="increasing"):
        interpolate_poses(np.array([0.0, 0.0, 1.0]), T, np.array([0.5]))
    with pytest.raises(ValueError, match="N >= 2"):
        interpolate_poses(np.array([0.0]), T[:1], np.array([0.5]))
    with pytest.raises(ValueError, match="poses"):
        interpolate_poses(np.array([0.0, 1.0]), T, np.array([0.5]))


@pytest.mark.parametrize("seed", range(5))
def test_nearest_rotation_projects_a_perturbed_rotation_and_keeps_a_rotation(seed: int) -> None:
    """A rotation comes back unchanged; a rotation plus 1e-7 noise comes back a rotation
    (orthonormal, det +1) within the noise of the original, as scipy's quaternion does."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    R = so3_exp(rng.normal(size=(4, 3)))
    np.testing.assert_allclose(nearest_rotation(R), R, atol=1e-15)
    noisy = R + rng.normal(scale=1e-7, size=R.shape)
    P = nearest_rotation(noisy)
    np.testing.assert_allclose(np.einsum("nji,njk->nik", P, P), np.broadcast_to(np.eye(3), P.shape),
                               atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(P), 1.0, atol=1e-15)
    np.testing.assert_allclose(P, R, atol=5e-7)
    np.testing.assert_allclose(P, Rotation.from_matrix(noisy).as_matrix(), atol=1e-12)
