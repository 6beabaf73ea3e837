"""Depth from disparity, dense/sparse disparity on a synthetic shifted texture."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.errors import ConfigError, VisionError
from odofuse.vision.depth import (
    DepthParams,
    depth_from_disparity,
    disparity_px,
    row_match_disparity_px,
    row_search_disparity_px,
    sample_disparity_px,
)


def test_depth_from_disparity_values_and_mask() -> None:
    d = np.array([[10.0, 0.0], [np.nan, -3.0], [np.inf, 20.0]])
    z = depth_from_disparity(d, fx_px=700.0, baseline_m=0.5)
    assert z.shape == d.shape
    assert z[0, 0] == pytest.approx(35.0)
    assert z[2, 1] == pytest.approx(17.5)
    assert np.isnan(z[0, 1]) and np.isnan(z[1, 0]) and np.isnan(z[1, 1]) and np.isnan(z[2, 0])


def test_depth_from_disparity_rejects_bad_calib() -> None:
    with pytest.raises(VisionError):
        depth_from_disparity(np.ones(3), fx_px=0.0, baseline_m=0.5)


def test_params_validation() -> None:
    with pytest.raises(ConfigError):
        DepthParams(num_disparities=100)
    with pytest.raises(ConfigError):
        DepthParams(method="magic")  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        DepthParams(method="bm", block_size=3)
    assert DepthParams.fast().method == "sparse"


def _textured_pair(shift_px: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A random smooth texture and the same texture seen with a constant disparity."""
    rng = np.random.default_rng(seed)
    base = rng.integers(0, 256, size=(120, 400)).astype(float)
    k = np.ones(3) / 3
    base = np.apply_along_axis(lambda r: np.convolve(r, k, "same"), 1, base)
    left = base[:, :-shift_px].astype(np.uint8)
    right = base[:, shift_px:].astype(np.uint8)
    return np.ascontiguousarray(left), np.ascontiguousarray(right)


@pytest.mark.parametrize("method", ["sgbm", "bm"])
def test_dense_disparity_recovers_constant_shift(method: str) -> None:
    left, right = _textured_pair(12)
    params = DepthParams(method=method, num_disparities=32,
                         block_size=5 if method == "sgbm" else 9)
    disp = disparity_px(left, right, params)
    assert disp.dtype == np.float32 and disp.shape == left.shape
    centre = disp[20:100, 60:340]
    assert np.isfinite(centre).mean() > 0.9
    assert np.nanmedian(centre) == pytest.approx(12.0, abs=0.1)


def test_dense_rejects_sparse_method_and_bad_images() -> None:
    left, right = _textured_pair(8)
    with pytest.raises(ConfigError):
        disparity_px(left, right, DepthParams.fast())
    with pytest.raises(VisionError):
        disparity_px(left, right[:, :-1], DepthParams())


def test_row_search_and_sample_agree_on_shift() -> None:
    left, right = _textured_pair(9, seed=1)
    uv = np.array([[100.0, 50.0], [200.3, 60.0], [300.0, 80.0], [1.0, 1.0]])
    d = row_search_disparity_px(left, right, uv, DepthParams(num_disparities=32))
    np.testing.assert_allclose(d[:3], 9.0, atol=0.15)
    assert np.isnan(d[3])  # too close to the border for a patch
    dmap = np.full(left.shape, 9.0, dtype=np.float32)
    dmap[0:5] = np.nan
    s = sample_disparity_px(dmap, np.array([[100.0, 50.0], [100.0, 2.0]]), radius_px=1)
    assert s[0] == pytest.approx(9.0) and np.isnan(s[1])


def test_row_match_with_descriptors() -> None:
    left, right = _textured_pair(7, seed=2)
    rng = np.random.default_rng(3)
    uv = np.column_stack([rng.uniform(40, 350, 30), rng.integers(10, 110, 30)]).astype(float)
    desc = rng.integers(0, 256, size=(30, 32), dtype=np.uint8)
    ur = uv - [7.0, 0.0]
    d = row_match_disparity_px(left, right, uv, desc, ur, desc.copy(), DepthParams.fast())
    ok = np.isfinite(d)
    assert ok.mean() > 0.8
    np.testing.assert_allclose(d[ok], 7.0, atol=0.15)


def test_lk_disparity_recovers_shift_and_rejects_out_of_range() -> None:
    from odofuse.vision.depth import lk_disparity_px

    left, right = _textured_pair(11, seed=4)
    rng = np.random.default_rng(5)
    uv = np.column_stack([rng.uniform(40, 350, 40), rng.uniform(20, 100, 40)])
    d = lk_disparity_px(left, right, uv, DepthParams.lk())
    ok = np.isfinite(d)
    assert ok.mean() > 0.8
    np.testing.assert_allclose(d[ok], 11.0, atol=0.1)
    # a disparity range that excludes 11 px rejects every match
    assert np.isnan(lk_disparity_px(left, right, uv, DepthParams.lk().with_(
        num_disparities=16, min_disparity=16))).all()
    with pytest.raises(ConfigError):
        DepthParams(lk_fb_max_px=0.0)
    with pytest.raises(ConfigError):
        disparity_px(left, right, DepthParams.lk())


def test_ncc_method_searches_rows_at_keypoints() -> None:
    from odofuse.vision.depth import keypoint_disparity_px

    left, right = _textured_pair(13, seed=6)
    rng = np.random.default_rng(7)
    uv = np.column_stack([rng.uniform(40, 350, 40), rng.uniform(20, 100, 40)])
    d = keypoint_disparity_px(left, right, uv, DepthParams.ncc())
    ok = np.isfinite(d)
    assert ok.mean() > 0.8
    np.testing.assert_allclose(d[ok], 13.0, atol=0.15)
    np.testing.assert_array_equal(d, row_search_disparity_px(left, right, uv, DepthParams.ncc()))
    with pytest.raises(ConfigError):
        disparity_px(left, right, DepthParams.ncc())
    with pytest.raises(ConfigError):
        DepthParams(method="zncc")


def test_ncc_subpixel_measures_the_disparity_at_the_keypoint_itself() -> None:
    """A slanted surface (disparity 10 + 0.35 v px, like a road): the disparity of a keypoint
    at a fractional row differs from its rounded pixel's by up to 0.18 px; sampling the
    patches at the keypoint (``ncc_subpixel``) removes that error."""
    import cv2

    rng = np.random.default_rng(3)
    h, w = 120, 400
    tex = cv2.GaussianBlur(rng.uniform(0, 255, (h, w + 80)).astype(np.float32), (0, 0), 1.2)
    tex = cv2.normalize(tex, None, 0, 255, cv2.NORM_MINMAX)
    disp_of_row = 10.0 + 0.35 * np.arange(h, dtype=np.float32)
    xs, ys = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    left = np.ascontiguousarray(tex[:, 40:40 + w]).astype(np.uint8)
    # right(x, y) = left(x + d(y), y)
    right = cv2.remap(tex, xs + 40 + disp_of_row[:, None], ys, cv2.INTER_CUBIC).astype(np.uint8)
    uv = np.column_stack([rng.uniform(90, 390, 300), rng.uniform(8, h - 9, 300)])
    truth = 10.0 + 0.35 * uv[:, 1]
    rounding = 0.35 * (np.rint(uv[:, 1]) - uv[:, 1])  # disparity(rounded pixel) - truth
    slope = {}
    for sub in (False, True):
        d = row_search_disparity_px(left, right, uv, DepthParams.ncc().with_(ncc_subpixel=sub))
        ok = np.isfinite(d) & (np.abs(d - truth) < 1.0)
        assert ok.mean() > 0.8
        slope[sub] = np.polyfit(rounding[ok], (d - truth)[ok], 1)[0]
    # the rounded search inherits the rounding error (slope ~1), the sub-pixel one does not
    assert slope[False] > 0.7, slope
    assert abs(slope[True]) < 0.3, slope


def test_ncc_left_right_check_keeps_consistent_matches_and_validates() -> None:
    left, right = _textured_pair(13, seed=6)
    rng = np.random.default_rng(8)
    uv = np.column_stack([rng.uniform(40, 350, 60), rng.uniform(20, 100, 60)])
    sub = DepthParams.ncc().with_(ncc_subpixel=True)
    d0 = row_search_disparity_px(left, right, uv, sub)
    d1 = row_search_disparity_px(left, right, uv, sub.with_(ncc_lr_check_px=1.0))
    assert np.isfinite(d0).mean() > 0.8
    # on a pure shift every correct match is consistent: the check drops none of them
    good = np.isfinite(d0) & (np.abs(d0 - 13.0) < 0.5)
    np.testing.assert_array_equal(d1[good], d0[good])
    full = row_search_disparity_px(left, right, uv, sub.with_(ncc_full_range=True))
    # the full range (128 px) never fits in this 387 px image left of u = 130
    assert np.all(np.isnan(full[uv[:, 0] < 130]))
    with pytest.raises(ConfigError):
        DepthParams(ncc_lr_check_px=-1.0, ncc_subpixel=True)
    with pytest.raises(ConfigError):
        DepthParams(ncc_lr_check_px=1.0)
    with pytest.raises(ConfigError):
        DepthParams(ncc_full_range=True)


def _pick_reference(score: np.ndarray, u_minus_clo: int, params: DepthParams) -> float:
    """The array form of the peak picking (before it went scalar), as a reference."""
    from odofuse.vision.depth import _parabola_offset

    j = int(np.argmax(score))
    best = float(score[j])
    if not np.isfinite(best) or best < params.min_ncc or j == 0 or j == len(score) - 1:
        return np.nan
    far = np.abs(np.arange(len(score)) - j) > 1
    if far.any():
        second = float(score[far].max())
        if (1.0 - second) < (1.0 - best) * (1.0 + params.sparse_uniqueness) + 1e-3:
            return np.nan
    off = float(_parabola_offset(score[j - 1:j], score[j:j + 1], score[j + 1:j + 2])[0])
    return float(u_minus_clo - (j + off))


@pytest.mark.parametrize("seed", range(4))
def test_scalar_peak_picking_equals_the_array_form(seed: int) -> None:
    from odofuse.vision.depth import _pick_disparity

    rng = np.random.default_rng(seed)
    params = DepthParams.ncc()
    n_valid = 0
    for _ in range(3000):
        n = int(rng.integers(1, 40))
        score = rng.uniform(-1.0, 1.0, n).astype(np.float32)
        if n > 2 and rng.random() < 0.7:  # a clear peak, sometimes at the border, or a tie
            j = int(rng.integers(0, n))
            score[j] = np.float32(rng.uniform(0.8, 1.0))
            if rng.random() < 0.1 and n > 4:
                score[(j + 3) % n] = score[j]
        u = int(rng.integers(0, 200))
        a, b = _pick_disparity(score, u, params), _pick_reference(score, u, params)
        assert (np.isnan(a) and np.isnan(b)) or a == b, (score, u, a, b)
        n_valid += int(np.isfinite(a))
    assert n_valid > 300
