"""A pair's pose from near 3-D points and far bearings (odofuse.core.pose_refine)."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import inv_T, make_T, so3_exp, so3_log, transform_points
from odofuse.core.pose_refine import epipolar_distance_px, refine_near_points_far_bearings

K = np.array([[707.0, 0.0, 601.0], [0.0, 707.0, 183.0], [0.0, 0.0, 1.0]])
F_B_PX_M = 707.0 * 0.537  # focal length times baseline


def _project(p_cam: np.ndarray) -> np.ndarray:
    uv = p_cam @ K.T
    return uv[:, :2] / uv[:, 2:3]


def _scene(rng: np.random.Generator, n_near: int = 80
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Near points (4-20 m), 300 far points (25-150 m) and a car-like ``T_curr_prev``
    (2.5 m forward: highway speed at 10 Hz)."""
    near = np.column_stack([rng.uniform(-8, 8, n_near), rng.uniform(-2, 1.5, n_near),
                            rng.uniform(4, 20, n_near)])
    far = np.column_stack([rng.uniform(-60, 60, 300), rng.uniform(-8, 1.5, 300),
                           rng.uniform(25, 150, 300)])
    T_prev_curr = make_T(so3_exp(rng.normal(0, 0.01, 3)), [0.05, -0.02, 2.5])
    return near, far, inv_T(T_prev_curr)


def _stereo_seen(p_m: np.ndarray, rng: np.random.Generator, disparity_std_px: float
                 ) -> np.ndarray:
    """The points as a stereo matcher with that disparity noise measures them."""
    d = F_B_PX_M / p_m[:, 2] + rng.normal(0, disparity_std_px, len(p_m))
    z = F_B_PX_M / np.maximum(d, 0.5)
    return p_m * (z / p_m[:, 2])[:, None]


@pytest.mark.parametrize("seed", range(5))
def test_epipolar_distance_is_zero_at_any_depth_and_grows_off_the_line(seed: int) -> None:
    rng = np.random.default_rng(seed)
    _, far, T_cp = _scene(rng)
    uv_prev = _project(far)
    uv_curr = _project(transform_points(T_cp, far))
    np.testing.assert_allclose(epipolar_distance_px(T_cp, uv_prev, uv_curr, K), 0.0, atol=1e-8)
    # the same rays at other depths project onto the same lines
    uv_other = _project(transform_points(T_cp, far * rng.uniform(0.3, 3.0, (len(far), 1))))
    np.testing.assert_allclose(epipolar_distance_px(T_cp, uv_prev, uv_other, K), 0.0,
                               atol=1e-7)
    # a pixel moved by n along the line's normal is n px off it
    shift = rng.normal(0, 2.0, len(far))
    d0 = epipolar_distance_px(T_cp, uv_prev, uv_curr + [1e-3, 0.0], K) / 1e-3
    d1 = epipolar_distance_px(T_cp, uv_prev, uv_curr + [0.0, 1e-3], K) / 1e-3
    normal = np.column_stack([d0, d1])
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-4)
    moved = uv_curr + shift[:, None] * normal
    np.testing.assert_allclose(epipolar_distance_px(T_cp, uv_prev, moved, K), shift, atol=1e-4)


def test_far_bearings_fix_the_rotation_and_leave_the_distance_to_near_points() -> None:
    """15 near points (few are tracked at speed) with 0.3 px disparity noise and 300 far
    bearings, 0.3 px pixel noise, over 10 seeds: the bearings cut the rotation error of the
    near points alone to a fifth (measured 0.21x) and leave the distance error as it was
    (1.06x). The far points' depths are never read."""
    rot, dist = np.zeros((10, 2)), np.zeros((10, 2))
    for seed in range(10):
        rng = np.random.default_rng(seed)
        near, far, T_cp = _scene(rng, n_near=15)
        uv_near = _project(transform_points(T_cp, near)) + rng.normal(0, 0.3, (15, 2))
        uv_far_prev = _project(far) + rng.normal(0, 0.3, (300, 2))
        uv_far = _project(transform_points(T_cp, far)) + rng.normal(0, 0.3, (300, 2))
        near_seen = _stereo_seen(near, rng, 0.3)
        start = make_T(so3_exp(np.full(3, 2e-3)) @ T_cp[:3, :3], T_cp[:3, 3] + 0.05)
        none = np.zeros((0, 2))
        for k, (a, b) in enumerate([(none, none), (uv_far_prev, uv_far)]):
            T = refine_near_points_far_bearings(start, near_seen, uv_near, a, b, K)
            rot[seed, k] = np.linalg.norm(so3_log(T[:3, :3] @ T_cp[:3, :3].T))
            dist[seed, k] = abs(np.linalg.norm(T[:3, 3]) / np.linalg.norm(T_cp[:3, 3]) - 1)
    rot_ratio = rot[:, 1].mean() / rot[:, 0].mean()
    dist_ratio = dist[:, 1].mean() / dist[:, 0].mean()
    assert rot_ratio < 0.27, rot_ratio
    assert dist_ratio < 1.25, dist_ratio


def test_too_few_near_points_return_the_start() -> None:
    T = make_T(np.eye(3), [0.0, 0.0, -1.0])
    out = refine_near_points_far_bearings(T, np.ones((2, 3)), np.ones((2, 2)),
                                          np.ones((50, 2)), np.ones((50, 2)), K)
    np.testing.assert_array_equal(out, T)
