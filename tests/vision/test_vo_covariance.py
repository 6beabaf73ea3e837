"""The per-pair pose covariance of the VO (``VoResult.cov_prev_curr``)."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import inv_T, make_T, so3_exp, so3_log, transform_points
from odofuse.errors import VisionError
from odofuse.vision._features import Features
from odofuse.vision.vo import (
    FrameFeatures,
    OrbFeatures,
    PnpParams,
    PointParams,
    VoParams,
    VoResult,
    estimate_pair,
)

K = np.array([[707.0, 0.0, 601.0], [0.0, 707.0, 183.0], [0.0, 0.0, 1.0]])
BASELINE_M = 0.537


def _frame(p_cam0_m: np.ndarray, uv_px: np.ndarray, desc: np.ndarray) -> FrameFeatures:
    fb = K[0, 0] * BASELINE_M
    return FrameFeatures(Features(uv_px, desc), fb / p_cam0_m[:, 2], p_cam0_m)


def test_pair_covariance_is_consistent_with_pixel_noise() -> None:
    """With exact 3-D points, 0.25 px noise on the current pixels and a RANSAC threshold
    of 3 px (12 sigma: every point an inlier, so that no inlier selection shrinks the
    error), the pose error ``[dt, phi]`` (``T_vo = [R exp(phi), t + dt]``) of the pair's
    estimate has a mean NEES near 6 under the pair's covariance (chi-square, 6 dof, 80
    pairs: 6 +- 0.8 at 2 sigma; measured 6.64)."""
    rng = np.random.default_rng(5)
    calib_like = type("C", (), {"K": K, "baseline_m": BASELINE_M})()
    vo = VoParams(features=OrbFeatures(ratio=0.8, mutual=False, guided_radius_px=20.0),
                  pnp=PnpParams(reprojection_error_px=3.0),
                  points=PointParams(max_depth_baselines=60.0))
    nees = []
    for _ in range(80):
        n = 300
        p_prev = np.column_stack([rng.uniform(-10, 10, n), rng.uniform(-2, 2, n),
                                  rng.uniform(4, 20, n)])
        T_pc = make_T(so3_exp(rng.normal(0, 0.02, 3)), [0.05, -0.02, 1.2])
        p_curr = transform_points(inv_T(T_pc), p_prev)
        uv_curr = p_curr @ K.T
        uv_curr = uv_curr[:, :2] / uv_curr[:, 2:3] + rng.normal(0, 0.25, (n, 2))
        uv_prev = p_prev @ K.T
        desc = rng.integers(0, 256, (n, 32), dtype=np.uint8)
        prev = _frame(p_prev, uv_prev[:, :2] / uv_prev[:, 2:3], desc)
        curr = _frame(p_curr, uv_curr, desc)
        est = estimate_pair(prev, curr, calib_like, vo, None)  # type: ignore[arg-type]
        assert est.T_prev_curr is not None and est.cov_prev_curr is not None
        T = est.T_prev_curr
        e = np.r_[T[:3, 3] - T_pc[:3, 3], so3_log(T_pc[:3, :3].T @ T[:3, :3])]
        nees.append(e @ np.linalg.solve(est.cov_prev_curr, e))
    assert 5.0 < np.mean(nees) < 7.2, np.mean(nees)


def test_vo_result_covariance_shape_is_checked() -> None:
    """``VoResult.cov_prev_curr`` must be (N-1, 6, 6)."""
    T = np.tile(np.eye(4), (3, 1, 1))
    ok = VoResult(T, [10] * 3, [8] * 3, [0.3] * 3, [False] * 3, np.tile(np.eye(6), (3, 1, 1)))
    assert ok.cov_prev_curr is not None and ok.cov_prev_curr.shape == (3, 6, 6)
    assert VoResult(T, [10] * 3, [8] * 3, [0.3] * 3, [False] * 3).cov_prev_curr is None
    with pytest.raises(VisionError, match="cov_prev_curr"):
        VoResult(T, [10] * 3, [8] * 3, [0.3] * 3, [False] * 3, np.zeros((2, 6, 6)))
