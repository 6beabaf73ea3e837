"""Depth from disparity, dense/sparse disparity on a synthetic shifted texture."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.errors import ConfigError, VisionError
from odofuse.vision.depth import (
    BmParams,
    LkParams,
    NccParams,
    SgbmParams,
    SparseParams,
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
    with pytest.raises(ConfigError, match="depth.num_disparities"):
        SgbmParams(num_disparities=100)
    with pytest.raises(ConfigError, match="depth.mode"):
        SgbmParams(mode="magic")
    with pytest.raises(ConfigError, match="depth.block_size"):
        BmParams(block_size=3)
    assert SgbmParams(block_size=3).block_size == 3
    assert (SgbmParams.method, BmParams.method, SparseParams.method) == ("sgbm", "bm", "sparse")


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
    cls = SgbmParams if method == "sgbm" else BmParams
    params = cls(num_disparities=32, block_size=5 if method == "sgbm" else 9)
    disp = disparity_px(left, right, params)
    assert disp.dtype == np.float32 and disp.shape == left.shape
    centre = disp[20:100, 60:340]
    assert np.isfinite(centre).mean() > 0.9
    assert np.nanmedian(centre) == pytest.approx(12.0, abs=0.1)


def test_dense_rejects_bad_images() -> None:
    left, right = _textured_pair(8)
    with pytest.raises(VisionError):
        disparity_px(left, right[:, :-1], SgbmParams())


def test_row_search_and_sample_agree_on_shift() -> None:
    left, right = _textured_pair(9, seed=1)
    uv = np.array([[100.0, 50.0], [200.3, 60.0], [300.0, 80.0], [1.0, 1.0]])
    d = row_search_disparity_px(left, right, uv, NccParams(num_disparities=32))
    np.testing.assert_allclose(d[:3], 9.0, atol=0.029)  # off by 0.023 px at most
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
    d = row_match_disparity_px(left, right, uv, desc, ur, desc.copy(), SparseParams())
    ok = np.isfinite(d)
    assert ok.mean() > 0.8
    np.testing.assert_allclose(d[ok], 7.0, atol=0.03)  # 0.024 px


def test_lk_disparity_recovers_shift_and_rejects_out_of_range() -> None:
    from odofuse.vision.depth import lk_disparity_px

    left, right = _textured_pair(11, seed=4)
    rng = np.random.default_rng(5)
    uv = np.column_stack([rng.uniform(40, 350, 40), rng.uniform(20, 100, 40)])
    lk = LkParams(win_px=11, levels=5)
    d = lk_disparity_px(left, right, uv, lk)
    ok = np.isfinite(d)
    assert ok.mean() > 0.8
    np.testing.assert_allclose(d[ok], 11.0, atol=0.071)  # 0.057 px
    # a disparity range that excludes 11 px rejects every match
    assert np.isnan(lk_disparity_px(left, right, uv, lk.with_(
        num_disparities=16, min_disparity=16))).all()
    with pytest.raises(ConfigError, match="depth.fb_max_px"):
        LkParams(fb_max_px=0.0)


def test_ncc_method_searches_rows_at_keypoints() -> None:
    from odofuse.vision.depth import keypoint_disparity_px

    left, right = _textured_pair(13, seed=6)
    rng = np.random.default_rng(7)
    uv = np.column_stack([rng.uniform(40, 350, 40), rng.uniform(20, 100, 40)])
    ncc = NccParams(patch_radius_px=3)
    d = keypoint_disparity_px(left, right, uv, ncc)
    ok = np.isfinite(d)
    assert ok.mean() > 0.8
    np.testing.assert_allclose(d[ok], 13.0, atol=0.086)  # 0.068 px
    np.testing.assert_array_equal(d, row_search_disparity_px(left, right, uv, ncc))
    with pytest.raises(ConfigError, match="depth.min_ncc"):
        NccParams(min_ncc=1.5)


def test_ncc_subpixel_measures_the_disparity_at_the_keypoint_itself() -> None:
    """A slanted surface (disparity 10 + 0.35 v px, like a road): the disparity of a keypoint
    at a fractional row differs from its rounded pixel's by up to 0.18 px; sampling the
    patches at the keypoint (``subpixel``) removes that error."""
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
        d = row_search_disparity_px(left, right, uv, NccParams(patch_radius_px=3, subpixel=sub))
        ok = np.isfinite(d) & (np.abs(d - truth) < 1.0)
        assert ok.mean() > 0.8
        slope[sub] = np.polyfit(rounding[ok], (d - truth)[ok], 1)[0]
    # the rounded search inherits the rounding error (slope ~1), the sub-pixel one does not
    assert slope[False] > 0.7, slope
    assert abs(slope[True]) < 0.026, slope  # 0.020


def test_ncc_left_right_check_keeps_consistent_matches_and_validates() -> None:
    left, right = _textured_pair(13, seed=6)
    rng = np.random.default_rng(8)
    uv = np.column_stack([rng.uniform(40, 350, 60), rng.uniform(20, 100, 60)])
    sub = NccParams(patch_radius_px=3, subpixel=True)
    d0 = row_search_disparity_px(left, right, uv, sub)
    d1 = row_search_disparity_px(left, right, uv, sub.with_(lr_check_px=1.0))
    assert np.isfinite(d0).mean() > 0.8
    # on a pure shift every correct match is consistent: the check drops none of them
    good = np.isfinite(d0) & (np.abs(d0 - 13.0) < 0.5)
    np.testing.assert_array_equal(d1[good], d0[good])
    full = row_search_disparity_px(left, right, uv, sub.with_(full_range=True))
    # the full range (128 px) never fits in this 387 px image left of u = 130
    assert np.all(np.isnan(full[uv[:, 0] < 130]))
    with pytest.raises(ConfigError, match="depth.lr_check_px"):
        NccParams(lr_check_px=-1.0, subpixel=True)
    with pytest.raises(ConfigError, match="depth.subpixel"):
        NccParams(lr_check_px=1.0)
    with pytest.raises(ConfigError, match="depth.subpixel"):
        NccParams(full_range=True)


def _row_search_reference(left: np.ndarray, right: np.ndarray, uv: np.ndarray,
                          params: NccParams) -> np.ndarray:
    """The row search as it was written before it searched all keypoints at once: one
    ``cv2.matchTemplate`` per keypoint (patches by ``cv2.getRectSubPix``), as a reference."""
    import cv2

    from odofuse.vision.depth.common import parabola_offset

    h, w = left.shape
    r = params.patch_radius_px
    side = 2 * r + 1
    d_lo, d_hi = params.min_disparity, params.min_disparity + params.num_disparities - 1
    out = np.full(len(uv), np.nan)
    for i, (u, v) in enumerate(uv if params.subpixel else np.rint(uv)):
        if not (r <= v <= h - 1 - r and r <= u <= w - 1 - r):
            continue
        hi = min(d_hi, int(np.floor(u - r)))
        lo = max(d_lo, int(np.ceil(u - (w - 1 - r))))
        if hi - lo < 2 or (params.full_range and hi < d_hi):
            continue
        tmpl = cv2.getRectSubPix(left, (side, side), (u, v), patchType=cv2.CV_32F)
        strip = cv2.getRectSubPix(right, (hi - lo + 1 + 2 * r, side), (u - 0.5 * (hi + lo), v),
                                  patchType=cv2.CV_32F)
        score = cv2.matchTemplate(strip, tmpl, cv2.TM_CCOEFF_NORMED)[0]  # j: disparity hi - j
        j = int(np.argmax(score))
        best = float(score[j])
        if not best >= params.min_ncc or j == 0 or j == len(score) - 1:
            continue
        far = np.abs(np.arange(len(score)) - j) > 1
        if len(score) > 3 and (1.0 - float(score[far].max())) < \
                (1.0 - best) * (1.0 + params.uniqueness) + 1e-3:
            continue
        off = float(parabola_offset(score[j - 1:j], score[j:j + 1], score[j + 1:j + 2])[0])
        out[i] = hi - j - off
    return out


@pytest.mark.parametrize("subpixel", [False, True])
def test_row_search_of_all_keypoints_at_once_equals_one_template_match_each(
        subpixel: bool) -> None:
    """The array row search against one ``cv2.matchTemplate`` per keypoint, on textured
    pairs of several disparities with a saturated band, keypoints up to the borders (a cut
    disparity range) and beyond them: the same keypoints get a disparity, and the same one
    to within float32 rounding of the scores. In a flat band, where OpenCV's scores are
    rounding noise (with sub-pixel patches it returns some disparities there), none is
    returned."""
    rng = np.random.default_rng(11 + subpixel)
    params = NccParams(patch_radius_px=3, subpixel=subpixel)
    r = params.patch_radius_px
    n_kept, n_all = 0, 0
    for d_true in (3, 13, 47, 120):
        left, right = _textured_pair(d_true, seed=d_true)
        left[60:70] = 128  # flat: NCC undefined
        left[:, 200:204] = 255
        h, w = left.shape
        uv = np.column_stack([rng.uniform(-2.0, w + 1.0, 400), rng.uniform(-2.0, h + 1.0, 400)])
        got = row_search_disparity_px(left, right, uv, params)
        ref = _row_search_reference(left, right, uv, params)
        flat = (uv[:, 1] > 60 + r) & (uv[:, 1] < 69 - r)
        assert flat.any() and np.all(np.isnan(got[flat]))
        got, ref = got[~flat], ref[~flat]
        same = np.isfinite(got) == np.isfinite(ref)
        assert same.mean() >= 0.99, d_true
        both = np.isfinite(got) & np.isfinite(ref)
        np.testing.assert_allclose(got[both], ref[both], atol=0.02)
        n_kept, n_all = n_kept + int(both.sum()), n_all + len(uv)
    assert n_kept > 0.4 * n_all
