"""Descriptor distances, the vectorised ratio test, guided matching and row-band candidates."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from odofuse.vision._features import (
    descriptor_distance,
    match,
    match_guided,
    mutual_check,
    ratio_test,
)
from odofuse.vision.depth.sparse import SparseParams, _ncc, _row_band_pairs

_POPCOUNT = np.array([bin(i).count("1") for i in range(256)])


def _ratio_test_reference(q: np.ndarray, t: np.ndarray, dist: np.ndarray,
                          ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Plain-Python Lowe ratio test (ties fail)."""
    out_q, out_t = [], []
    for qi in np.unique(q):
        sel = np.flatnonzero(q == qi)
        d = dist[sel]
        order = np.argsort(d, kind="stable")
        second = d[order[1]] if len(d) > 1 else np.inf
        if d[order[0]] < ratio * second:
            out_q.append(qi)
            out_t.append(t[sel[order[0]]])
    return np.array(out_q, dtype=int), np.array(out_t, dtype=int)


@pytest.mark.parametrize("seed", range(6))
def test_ratio_test_matches_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 400
    q = rng.integers(0, 60, n)
    t = rng.integers(0, 500, n)
    dist = rng.integers(0, 40, n).astype(float)  # integer distances: many ties
    for ratio in (0.6, 0.8, 1.0):
        got = ratio_test(q, t, dist, ratio)
        want = _ratio_test_reference(q, t, dist, ratio)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


def test_ratio_test_empty_and_single_candidate() -> None:
    e = np.zeros(0, dtype=int)
    assert len(ratio_test(e, e, np.zeros(0), 0.8)[0]) == 0
    q, t = ratio_test(np.array([3]), np.array([7]), np.array([5.0]), 0.8)
    assert q.tolist() == [3] and t.tolist() == [7]


@pytest.mark.parametrize("width", [32, 61])
def test_hamming_distance_matches_popcount_table(width: int) -> None:
    rng = np.random.default_rng(width)
    a = rng.integers(0, 256, (50, width), dtype=np.uint8)
    b = rng.integers(0, 256, (70, width), dtype=np.uint8)
    ia, ib = rng.integers(0, 50, 200), rng.integers(0, 70, 200)
    want = _POPCOUNT[np.bitwise_xor(a[ia], b[ib])].sum(axis=1)
    np.testing.assert_array_equal(descriptor_distance(a, ia, b, ib), want)


def test_l2_distance() -> None:
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(20, 128)).astype(np.float32), rng.normal(size=(30, 128))
    ia, ib = rng.integers(0, 20, 40), rng.integers(0, 30, 40)
    np.testing.assert_allclose(descriptor_distance(a, ia, b, ib),
                               np.linalg.norm(a[ia] - b[ib], axis=1), rtol=1e-5)


def _flip_bits(desc: np.ndarray, rng: np.random.Generator, n_bits: int) -> np.ndarray:
    out = desc.copy()
    for row in out:
        for bit in rng.choice(desc.shape[1] * 8, n_bits, replace=False):
            row[bit // 8] ^= np.uint8(1 << (bit % 8))
    return out


def test_match_guided_recovers_permutation_within_window() -> None:
    rng = np.random.default_rng(4)
    n = 300
    desc_a = rng.integers(0, 256, (n, 32), dtype=np.uint8)
    uv_a = np.column_stack([rng.uniform(0, 1200, n), rng.uniform(0, 370, n)])
    perm = rng.permutation(n)
    desc_b = _flip_bits(desc_a, rng, 10)[perm]
    uv_b = (uv_a + rng.normal(0, 3.0, (n, 2)))[perm]
    uv_pred = uv_a.copy()
    uv_pred[:5] = np.nan  # no prediction: no match
    ab = match_guided(uv_pred, desc_a, uv_b, desc_b, 20.0, 0.8)
    assert len(ab) > 0.9 * (n - 5)
    assert not np.isin(ab[:, 0], np.arange(5)).any()
    inv = np.argsort(perm)  # b index of a's point
    np.testing.assert_array_equal(ab[:, 1], inv[ab[:, 0]])
    assert len(np.unique(ab[:, 1])) == len(ab)  # one-to-one
    # a prediction 60 px off finds nothing of its own
    ab_far = match_guided(uv_a + [60.0, 0.0], desc_a, uv_b, desc_b, 20.0, 0.8, 64.0)
    assert np.sum(ab_far[:, 1] == inv[ab_far[:, 0]]) <= 0.1 * n


def test_match_guided_max_distance_and_empty() -> None:
    rng = np.random.default_rng(5)
    desc = rng.integers(0, 256, (10, 32), dtype=np.uint8)
    uv = rng.uniform(0, 100, (10, 2))
    noisy = _flip_bits(desc, rng, 40)
    assert len(match_guided(uv, desc, uv, noisy, 1.0, 0.8, max_distance=20.0)) == 0
    assert len(match_guided(uv, desc, uv, noisy, 1.0, 0.8)) == 10
    assert match_guided(np.full((10, 2), np.nan), desc, uv, desc, 5.0, 0.8).shape == (0, 2)
    assert match_guided(uv, desc, np.zeros((0, 2)), desc[:0], 5.0, 0.8).shape == (0, 2)


def test_bruteforce_match_on_subset_equals_full_then_filter() -> None:
    """Without the mutual check, matching only some queries changes no match."""
    rng = np.random.default_rng(6)
    a = rng.integers(0, 256, (200, 32), dtype=np.uint8)
    b = np.vstack([_flip_bits(a[:150], rng, 20), rng.integers(0, 256, (50, 32), dtype=np.uint8)])
    keep = rng.random(200) < 0.4
    full = match(a, b, True, 0.8, False)
    full = full[keep[full[:, 0]]]
    idx = np.flatnonzero(keep)
    sub = match(a[idx], b, True, 0.8, False)
    np.testing.assert_array_equal(np.column_stack([idx[sub[:, 0]], sub[:, 1]]), full)


@pytest.mark.parametrize(("binary", "seed"), [(True, 7), (False, 8)])
def test_mutual_match_on_subset_equals_full_then_filter(binary: bool, seed: int) -> None:
    """With the mutual check, matching only some queries and looking back over all of them
    gives the matches of the full mutual match among those queries (the VO's usable ones)."""
    rng = np.random.default_rng(seed)
    # a holds 150 descriptors and a near copy of each; b a noisier copy of the first 150, so
    # the nearest of a to b[i] is a[i] or a[i + 150]: a kept query whose twin is not kept
    # fails the full mutual check, which a look-back over the kept queries alone would miss
    if binary:
        a0 = rng.integers(0, 256, (150, 32), dtype=np.uint8)
        a, b = np.vstack([a0, _flip_bits(a0, rng, 4)]), _flip_bits(a0, rng, 25)
    else:
        a0 = rng.uniform(0, 100, (150, 128))
        a = np.vstack([a0, a0 + rng.normal(0, 2, a0.shape)]).astype(np.float32)
        b = (a0 + rng.normal(0, 8, a0.shape)).astype(np.float32)
    keep = rng.random(len(a)) < 0.4
    full = match(a, b, binary, 0.8, True)
    full = full[keep[full[:, 0]]]
    idx = np.flatnonzero(keep)
    sub = match(a[idx], b, binary, 0.8, False)
    ab = np.column_stack([idx[sub[:, 0]], sub[:, 1]])
    got = mutual_check(ab, a, b, binary)
    assert len(full) > 20 and len(got) < len(ab)  # the check removed some
    np.testing.assert_array_equal(got, full)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("band", [2.0, 0.5, 3.3])
def test_row_band_pairs_equal_brute_force(seed: int, band: float) -> None:
    rng = np.random.default_rng(seed)
    uv = np.column_stack([rng.uniform(0, 600, 300), rng.uniform(0, 60, 300)])
    ur = np.column_stack([rng.uniform(0, 600, 400), rng.uniform(0, 60, 400)])
    ur[:20] = uv[:20] - [[10.0, 0.0]]  # exact band and disparity edges
    ur[20:30] = uv[20:30] - [[0.0, band]]
    params = SparseParams(num_disparities=64, row_band_px=band)
    q, t = _row_band_pairs(uv, ur, params)
    du = uv[:, None, 0] - ur[None, :, 0]
    dv = np.abs(uv[:, None, 1] - ur[None, :, 1])
    want = np.argwhere((du >= 0) & (du <= 63) & (dv <= band))
    got = np.column_stack([q, t])
    assert np.all(np.diff(q) >= 0)
    np.testing.assert_array_equal(got[np.lexsort((got[:, 1], got[:, 0]))], want)


def test_ncc_matches_zero_mean_definition() -> None:
    rng = np.random.default_rng(7)
    pl = rng.integers(0, 256, (40, 49)).astype(np.uint8)
    pr = rng.integers(0, 256, (40, 5, 49)).astype(np.uint8)
    pr[:, 2] = np.clip(pl.astype(int) * 0.5 + 20, 0, 255).astype(np.uint8)  # affine copy
    pr[0, 0] = 17  # flat patch scores 0
    a = pl - pl.mean(axis=-1, keepdims=True)
    b = pr - pr.mean(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        want = np.einsum("kn,kjn->kj", a, b) / (
            np.linalg.norm(a, axis=-1)[:, None] * np.linalg.norm(b, axis=-1))
    want[0, 0] = 0.0
    got = _ncc(pl, pr)
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert np.all(got[:, 2] > 0.99)


def test_klt_tracker_keeps_ids_of_tracked_points() -> None:
    from odofuse.vision._features import KltTracker, match_ids

    rng = np.random.default_rng(0)
    base = rng.integers(0, 256, size=(200, 420)).astype(np.float32)
    base = cv2.GaussianBlur(base, (0, 0), 1.5)
    img0 = np.clip(base[:, 10:410], 0, 255).astype(np.uint8)
    img1 = np.clip(base[:, 7:407], 0, 255).astype(np.uint8)  # content moves 3 px right
    trk = KltTracker(n_features=300, min_distance_px=8.0, win_px=11, levels=2)
    f0 = trk.track(img0)
    f1 = trk.track(img1)
    assert 100 < len(f0) <= 300 and len(f1) <= 300
    ab = match_ids(f0.desc, f1.desc)
    assert len(ab) > 0.8 * len(f0)
    flow = f1.uv_px[ab[:, 1]] - f0.uv_px[ab[:, 0]]
    np.testing.assert_allclose(flow, np.broadcast_to([3.0, 0.0], flow.shape), atol=0.1)
    new = np.setdiff1d(f1.desc[:, 0], f0.desc[:, 0])
    assert np.all(new > f0.desc.max())  # re-detected corners get fresh ids
    trk.reset()
    assert np.intersect1d(trk.track(img1).desc, f1.desc).size == 0


def _textured(shift_px: int, width: int = 400) -> np.ndarray:
    rng = np.random.default_rng(0)
    base = cv2.GaussianBlur(rng.integers(0, 256, size=(200, 440)).astype(np.float32), (0, 0), 1.5)
    return base[:, 20 - shift_px:20 - shift_px + width]


def test_klt_max_age_ends_tracks_but_matches_their_last_pair() -> None:
    from odofuse.vision._features import KltTracker, match_ids

    imgs = [np.clip(_textured(3 * k), 0, 255).astype(np.uint8) for k in range(3)]
    trk = KltTracker(n_features=300, min_distance_px=8.0, win_px=11, levels=2, max_age=1)
    f = [trk.track(im) for im in imgs]
    assert len(match_ids(f[0].desc, f[1].desc)) > 0.8 * len(f[0])  # the first pair matches
    assert len(match_ids(f[0].desc, f[2].desc)) == 0  # ... but those tracks end at frame 1
    assert len(match_ids(f[1].desc, f[2].desc)) > 100  # frame 1's new corners go on
    keep = KltTracker(n_features=300, min_distance_px=8.0, win_px=11, levels=2)
    g = [keep.track(im) for im in imgs]
    assert len(match_ids(g[0].desc, g[2].desc)) > 0.8 * len(g[0])  # default: no age limit


def test_klt_err_ratio_drops_windows_that_change_appearance() -> None:
    from odofuse.vision._features import KltTracker, match_ids

    img0 = np.clip(_textured(0), 0, 255).astype(np.uint8)
    moved = _textured(3)
    moved[:, 200:] = 1.2 * moved[:, 200:] - 10.0  # the right half changes contrast
    img1 = np.clip(moved, 0, 255).astype(np.uint8)
    kept = {}
    for ratio in (0.0, 1.5):
        trk = KltTracker(n_features=300, min_distance_px=8.0, win_px=11, levels=2,
                         err_ratio=ratio)
        f0 = trk.track(img0)
        ab = match_ids(f0.desc, trk.track(img1).desc)
        kept[ratio] = f0.uv_px[ab[:, 0], 0]
    right = (kept[0.0] > 210).sum()
    assert right > 50  # without the check LK follows the changed half
    assert (kept[1.5] > 210).sum() < 0.2 * right  # with it those tracks are dropped
    assert (kept[1.5] < 190).sum() > 0.8 * (kept[0.0] < 190).sum()  # the rest stays


def test_match_ids() -> None:
    from odofuse.vision._features import match_ids

    ab = match_ids(np.array([[5], [2], [9]]), np.array([[9], [1], [5]]))
    np.testing.assert_array_equal(ab, [[0, 2], [2, 0]])
