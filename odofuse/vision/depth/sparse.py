"""Sparse stereo at the keypoints by row matching (ORB-SLAM2's stereo matching).

No dense map: each left keypoint is matched by descriptor among the right image's
keypoints on its rectified row band, then refined by NCC with a parabolic sub-pixel fit
(:func:`row_match_disparity_px`). Much faster than a dense map when only a few thousand
keypoints need depth (the fast VO preset). Keypoints without descriptors (KLT) get the NCC
row search of :mod:`odofuse.vision.depth.ncc` with this method's patch settings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from odofuse.core.checks import at_least, between, check
from odofuse.vision._features import descriptor_distance, ratio_test
from odofuse.vision.depth.common import check_pair, parabola_offset
from odofuse.vision.depth.ncc import NccParams, PatchParams, row_search_disparity_px

__all__ = ["SparseParams", "sparse_disparity_px", "row_match_disparity_px"]


@dataclass(frozen=True)
class SparseParams(PatchParams):
    """``depth=sparse``: the patch match and the row matching's own settings.

    Attributes
    ----------
    row_band_px : right keypoints within this many rows are candidates.
    row_ratio : descriptor ratio test among the candidates.
    refine_px : NCC refinement range around the descriptor match (px).
    """

    method: ClassVar[str] = "sparse"
    row_band_px: float = 2.0
    row_ratio: float = 0.9
    refine_px: int = 2

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self, "depth", row_band_px=at_least(0.0),
              row_ratio=between(0.0, 1.0, open_lo=True), refine_px=at_least(0))

    def row_search(self) -> NccParams:
        """The NCC row search with this method's range and patch (keypoints without
        descriptors)."""
        return NccParams(num_disparities=self.num_disparities,
                         min_disparity=self.min_disparity,
                         patch_radius_px=self.patch_radius_px, min_ncc=self.min_ncc,
                         uniqueness=self.uniqueness)


def sparse_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                        params: SparseParams, desc: np.ndarray | None = None,
                        right_uv_px: np.ndarray | None = None,
                        right_desc: np.ndarray | None = None) -> np.ndarray:
    """Disparity at given left keypoints by matching along the rectified row.

    With right-image keypoints and descriptors (``desc``, ``right_uv_px``, ``right_desc``)
    this is :func:`row_match_disparity_px` (fast, ORB-SLAM2's stereo matching); without,
    it is :func:`~odofuse.vision.depth.ncc.row_search_disparity_px` (an exhaustive NCC
    search along the row).
    """
    if desc is not None and right_uv_px is not None and right_desc is not None:
        return row_match_disparity_px(left, right, uv_px, desc, right_uv_px, right_desc, params)
    return row_search_disparity_px(left, right, uv_px, params.row_search())


def row_match_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                           desc: np.ndarray, right_uv_px: np.ndarray, right_desc: np.ndarray,
                           params: SparseParams) -> np.ndarray:
    """Disparity of left keypoints matched to right keypoints on the same row band.

    Each left descriptor is matched (ratio test ``params.row_ratio``) among the right
    keypoints within ``params.row_band_px`` rows and the disparity range; the integer
    disparity is then refined by NCC of a ``(2r+1)^2`` patch over +-``params.refine_px``
    pixels with a parabolic sub-pixel fit (as ORB-SLAM2's ``ComputeStereoMatches``).

    Parameters
    ----------
    left, right : (H, W) uint8 rectified images. uv_px : (N, 2) left keypoints (px).
    desc : (N, D) their descriptors (uint8: Hamming, else L2).
    right_uv_px : (M, 2) right keypoints (px). right_desc : (M, D) their descriptors.

    Returns
    -------
    (N,) float64 disparity (px), NaN where no reliable match was found.
    """
    check_pair(left, right)
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    ur = np.asarray(right_uv_px, dtype=float).reshape(-1, 2)
    out = np.full(len(uv), np.nan)
    if len(uv) == 0 or len(ur) < 2:
        return out
    q, t = _row_band_pairs(uv, ur, params)
    if len(q) == 0:
        return out
    dist = descriptor_distance(desc, q, right_desc, t)
    best_q, best_t = ratio_test(q, t, dist, params.row_ratio)
    if len(best_q) == 0:
        return out
    d0 = uv[best_q, 0] - ur[best_t, 0]
    out[best_q] = _refine_ncc(left, right, uv[best_q], d0, params)
    return out


def _row_band_pairs(uv: np.ndarray, ur: np.ndarray,
                    params: SparseParams) -> tuple[np.ndarray, np.ndarray]:
    """Candidate (left, right) index pairs on the same row band within the disparity range.

    The right keypoints are sorted by (integer row, column); for each left keypoint and each
    integer row of its band, one binary search finds the right keypoints whose column lies in
    the disparity range, so only near candidates are ever formed (no Python loop).

    Returns
    -------
    ``(q, t)`` index arrays, ``q`` (left) non-decreasing.
    """
    band = params.row_band_px
    d_lo = params.min_disparity
    d_hi = params.max_disparity
    stride = float(np.ceil(max(ur[:, 0].max(), uv[:, 0].max())) + d_hi + 4)
    key = np.floor(ur[:, 1]) * stride + ur[:, 0]
    order = np.argsort(key, kind="stable")
    key = key[order]
    n_rows = int(np.floor(2 * band)) + 2
    row0 = np.floor(uv[:, 1] - band)
    rows = row0[:, None] + np.arange(n_rows)[None, :]  # (N, n_rows)
    base = rows * stride
    eps = 1e-6
    lo = np.searchsorted(key, (base + (uv[:, 0] - d_hi)[:, None] - eps).ravel(), side="left")
    hi = np.searchsorted(key, (base + (uv[:, 0] - d_lo)[:, None] + eps).ravel(), side="right")
    counts = np.maximum(hi - lo, 0)
    q = np.repeat(np.repeat(np.arange(len(uv)), n_rows), counts)
    starts = np.repeat(lo - np.r_[0, np.cumsum(counts)[:-1]], counts)
    t = order[np.arange(len(q)) + starts]
    du = uv[q, 0] - ur[t, 0]
    keep = (du >= d_lo) & (du <= d_hi) & (np.abs(ur[t, 1] - uv[q, 1]) <= band)
    return q[keep], t[keep]


def _refine_ncc(left: np.ndarray, right: np.ndarray, uv: np.ndarray, d0: np.ndarray,
                params: SparseParams) -> np.ndarray:
    """Sub-pixel disparity by NCC over integer disparities round(d0) +- refine_px (vectorised)."""
    h, w = left.shape
    r, k = params.patch_radius_px, params.refine_px
    u = np.rint(uv[:, 0]).astype(int)
    v = np.rint(uv[:, 1]).astype(int)
    offs = np.arange(-k - 1, k + 2)  # one more each side for the parabola
    d_int = np.rint(d0).astype(int)[:, None] + offs[None, :]  # (K, 2k+3)
    c_right = u[:, None] - d_int
    ok = (v >= r) & (v < h - r) & (u >= r) & (u < w - r) & \
        (c_right.min(axis=1) >= r) & (c_right.max(axis=1) < w - r) & (d_int.min(axis=1) > 0)
    out = np.full(len(uv), np.nan)
    if not ok.any():
        return out
    win_l = sliding_window_view(left, (2 * r + 1, 2 * r + 1))
    win_r = sliding_window_view(right, (2 * r + 1, 2 * r + 1))
    u, v, c_right, d_int = u[ok], v[ok], c_right[ok], d_int[ok]
    score = _ncc(win_l[v - r, u - r].reshape(len(u), -1),
                 win_r[v[:, None] - r, c_right - r].reshape(len(u), len(offs), -1))
    inner = score[:, 1:-1]
    j = np.argmax(inner, axis=1) + 1
    rows = np.arange(len(u))
    best = score[rows, j]
    off = parabola_offset(score[rows, j - 1], best, score[rows, j + 1])
    disp = d_int[rows, j] + off  # score index j is disparity d_int[:, j], increasing with j
    disp[(best < params.min_ncc) | ~np.isfinite(best)] = np.nan
    out[ok] = disp
    return out


def _ncc(pl: np.ndarray, pr: np.ndarray) -> np.ndarray:
    """Zero-mean NCC of (K, n) left patches with (K, J, n) right patches -> (K, J).

    From sums (one pass each over the right patches, no zero-mean copies); a flat patch
    scores 0. The sums of 8-bit products are exact in float32 while they stay below 2**24
    (patches up to 15 x 15), which halves the work; larger patches use float64.
    """
    n = pl.shape[-1]
    dtype = np.float32 if n * 255 * 255 < 2**24 else np.float64
    a = pl.astype(dtype)
    b = pr.astype(dtype)
    sa = a.sum(axis=-1, dtype=np.float64)
    sb = b.sum(axis=-1, dtype=np.float64)
    var_a = np.einsum("kn,kn->k", a, a).astype(np.float64) - sa * sa / n
    var_b = np.einsum("kjn,kjn->kj", b, b).astype(np.float64) - sb * sb / n
    cov = np.einsum("kjn,kn->kj", b, a).astype(np.float64) - sb * sa[:, None] / n
    den = np.sqrt(np.maximum(var_a[:, None] * var_b, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 1e-9, cov / den, 0.0)
