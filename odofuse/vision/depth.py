"""Stereo disparity and depth on rectified grayscale pairs (OpenCV).

Five methods, chosen by :class:`DepthParams.method`:

- ``"sgbm"`` (default, the thesis's choice): dense semi-global block matching
  (``cv2.StereoSGBM``), the disparity of a keypoint is read from the dense map;
- ``"bm"``: dense block matching (``cv2.StereoBM``), faster, with holes;
- ``"sparse"``: no dense map. Each given left keypoint is matched along its rectified row in
  the right image (normalised cross-correlation of a patch, ``cv2.matchTemplate``) with a
  uniqueness test and parabolic sub-pixel refinement. Much faster than a dense map when only
  a few thousand keypoints need depth (the fast VO preset);
- ``"lk"``: no dense map either. Each left keypoint is tracked into the right image by
  pyramidal Lucas-Kanade (``cv2.calcOpticalFlowPyrLK``, sub-pixel by construction) and back
  again; a match must return to within ``lk_fb_max_px``, stay on its row (``row_band_px``)
  and fall in the disparity range (VINS-Fusion's stereo matching);
- ``"ncc"``: no dense map. Each left keypoint gets the exhaustive NCC row search of
  ``"sparse"`` (:func:`row_search_disparity_px`) whatever the detector, no descriptors
  needed; with a 7 x 7 patch (:meth:`DepthParams.ncc`) it is the KLT VO preset's stereo. On
  KITTI it keeps about 1.4x (06) to 3x (0039) more keypoints than ``"lk"``, whose 2-D search
  drifts off the row, and its disparities agree with SGBM's to a median 0.00-0.03 px where
  ``"lk"`` reads 0.05-0.07 px low (a +0.5 % scale error of the VO on 06).

Disparities are in pixels, ``NaN`` where invalid; depth is ``fx * baseline / disparity``
(metres, along the optical axis of cam0).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from odofuse.errors import ConfigError, VisionError
from odofuse.vision._features import descriptor_distance, ratio_test

__all__ = [
    "DepthParams",
    "disparity_px",
    "depth_from_disparity",
    "sample_disparity_px",
    "sparse_disparity_px",
    "row_match_disparity_px",
    "row_search_disparity_px",
    "keypoint_disparity_px",
    "lk_disparity_px",
]

_SGBM_MODES = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "sgbm_3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}


@dataclass(frozen=True)
class DepthParams:
    """Stereo matching settings.

    Attributes
    ----------
    method : ``"sgbm"`` (default), ``"bm"``, ``"sparse"``, ``"lk"`` or ``"ncc"``.
    num_disparities : disparity search range (px), a positive multiple of 16.
    min_disparity : smallest disparity searched (px).
    block_size : matching block side (px), odd; BM needs >= 5.
    p1, p2 : SGBM smoothness penalties; ``None`` gives ``8 * block_size**2`` and
        ``32 * block_size**2`` (OpenCV's recommended values for one channel).
    disp12_max_diff : left-right consistency tolerance (px), negative disables.
    uniqueness_ratio : margin (percent) by which the best cost must beat the second best.
    speckle_window_size : largest speckle region (px) removed, 0 disables.
    speckle_range : disparity variation within a connected component (px).
    pre_filter_cap : clipping of the prefiltered image.
    mode : SGBM variant: ``"sgbm"`` (5 directions), ``"hh"`` (8 directions, full DP),
        ``"sgbm_3way"``, ``"hh4"``.
    sample_radius_px : reading a keypoint's disparity from a dense map: median of the valid
        values in the ``(2r+1)^2`` window around the rounded position (0: that pixel only).
    sample_max_spread_px : reject a keypoint whose window disparities spread (max - min) more
        than this (depth discontinuity); ``inf`` disables.
    patch_radius_px : sparse and ncc methods: half side of the matched patch (px).
    min_ncc : sparse and ncc methods: smallest normalised cross-correlation accepted.
    sparse_uniqueness : row search: the second best cost ``1 - ncc`` (more than 1 px away
        from the best) must exceed the best by this fraction.
    row_band_px : row matching: right keypoints within this many rows are candidates.
    row_ratio : row matching: descriptor ratio test among the candidates.
    refine_px : row matching: NCC refinement range around the descriptor match (px).
    lk_win_px : ``"lk"``: Lucas-Kanade window side (px).
    lk_levels : ``"lk"``: pyramid levels above the image (disparities up to about
        ``2**lk_levels * lk_win_px / 2`` px are found from a zero initial disparity).
    lk_fb_max_px : ``"lk"``: largest left-right-left error of a kept match (px).
    ncc_subpixel : row search: sample both patches at the keypoint's sub-pixel position
        (bilinear) instead of its rounded pixel, so the disparity is the keypoint's own.
    ncc_full_range : row search (with ``ncc_subpixel``): reject a keypoint whose disparity
        range does not fit in the right image (its match may lie outside, as SGBM's invalid
        left band).
    ncc_lr_check_px : row search (with ``ncc_subpixel``): > 0 searches the matched right
        patch back along the left row and rejects the match when it lands farther than
        this from the keypoint (left-right consistency); 0 disables.
    """

    method: Literal["sgbm", "bm", "sparse", "lk", "ncc"] = "sgbm"
    num_disparities: int = 128
    min_disparity: int = 0
    block_size: int = 5
    p1: int | None = None
    p2: int | None = None
    disp12_max_diff: int = 1
    uniqueness_ratio: int = 10
    speckle_window_size: int = 100
    speckle_range: int = 2
    pre_filter_cap: int = 63
    mode: str = "sgbm_3way"
    sample_radius_px: int = 1
    sample_max_spread_px: float = 1.0
    patch_radius_px: int = 5
    min_ncc: float = 0.8
    sparse_uniqueness: float = 0.02
    row_band_px: float = 2.0
    row_ratio: float = 0.9
    refine_px: int = 2
    lk_win_px: int = 21
    lk_levels: int = 3
    lk_fb_max_px: float = 0.5
    ncc_subpixel: bool = False
    ncc_full_range: bool = False
    ncc_lr_check_px: float = 0.0

    def __post_init__(self) -> None:
        if self.method not in ("sgbm", "bm", "sparse", "lk", "ncc"):
            raise ConfigError(f"depth.method: unknown {self.method!r} "
                              "(sgbm, bm, sparse, lk, ncc)")
        if self.lk_win_px < 3 or self.lk_levels < 0 or not self.lk_fb_max_px > 0:
            raise ConfigError(f"depth.lk_*: need lk_win_px >= 3, lk_levels >= 0, "
                              f"lk_fb_max_px > 0, got {self.lk_win_px}, {self.lk_levels}, "
                              f"{self.lk_fb_max_px}")
        if self.num_disparities <= 0 or self.num_disparities % 16:
            raise ConfigError(
                f"depth.num_disparities: must be a positive multiple of 16, got "
                f"{self.num_disparities}")
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise ConfigError(f"depth.block_size: must be odd and >= 1, got {self.block_size}")
        if self.method == "bm" and not 5 <= self.block_size <= 255:
            raise ConfigError(f"depth.block_size: BM needs 5..255, got {self.block_size}")
        if self.mode not in _SGBM_MODES:
            raise ConfigError(f"depth.mode: unknown {self.mode!r} ({', '.join(_SGBM_MODES)})")
        if self.patch_radius_px < 1:
            raise ConfigError(f"depth.patch_radius_px: must be >= 1, got {self.patch_radius_px}")
        if self.sample_radius_px < 0:
            raise ConfigError(f"depth.sample_radius_px: must be >= 0, got {self.sample_radius_px}")
        if not -1.0 <= self.min_ncc <= 1.0:
            raise ConfigError(f"depth.min_ncc: must be in [-1, 1], got {self.min_ncc}")
        if not self.ncc_lr_check_px >= 0:
            raise ConfigError(f"depth.ncc_lr_check_px: must be >= 0 (0 disables), got "
                              f"{self.ncc_lr_check_px}")
        if (self.ncc_full_range or self.ncc_lr_check_px > 0) and not self.ncc_subpixel:
            raise ConfigError("depth.ncc_full_range and depth.ncc_lr_check_px need "
                              "depth.ncc_subpixel=true")

    @classmethod
    def fast(cls) -> DepthParams:
        """The fast preset: sparse row matching at the keypoints (no dense map)."""
        return cls(method="sparse")

    @classmethod
    def lk(cls) -> DepthParams:
        """Stereo by Lucas-Kanade at the keypoints (pair with :meth:`VoParams.klt`): 11 px
        window (a 21 px one smooths across depth edges), 5 pyramid levels."""
        return cls(method="lk", lk_win_px=11, lk_levels=5)

    @classmethod
    def ncc(cls) -> DepthParams:
        """NCC row search at the keypoints with a 7 x 7 patch (pair with
        :meth:`VoParams.klt`, the KLT preset's stereo); the sparse method's 11 x 11 patch
        and a 9 x 9 one did worse on the synthetic drive or on KITTI 06."""
        return cls(method="ncc", patch_radius_px=3)

    @classmethod
    def ncc_sub(cls) -> DepthParams:
        """:meth:`ncc` with the patches sampled at the keypoint's sub-pixel position (the
        stereo of :meth:`VoParams.klt_f2f`, the default, and :meth:`VoParams.klt_dense`)."""
        return cls(method="ncc", patch_radius_px=3, ncc_subpixel=True)

    def with_(self, **changes: object) -> DepthParams:
        """A copy with some fields changed (validated)."""
        return replace(self, **changes)


def _check_pair(left: np.ndarray, right: np.ndarray) -> None:
    for name, img in (("left", left), ("right", right)):
        if img.ndim != 2 or img.dtype != np.uint8:
            raise VisionError(f"{name} image must be (H, W) uint8, got {img.shape} {img.dtype}")
    if left.shape != right.shape:
        raise VisionError(f"stereo images differ in size: {left.shape} vs {right.shape}")


def _matcher(params: DepthParams) -> cv2.StereoMatcher:
    if params.method == "bm":
        m = cv2.StereoBM_create(numDisparities=params.num_disparities, blockSize=params.block_size)
        m.setMinDisparity(params.min_disparity)
        m.setUniquenessRatio(params.uniqueness_ratio)
        m.setSpeckleWindowSize(params.speckle_window_size)
        m.setSpeckleRange(params.speckle_range)
        m.setDisp12MaxDiff(params.disp12_max_diff)
        m.setPreFilterCap(min(params.pre_filter_cap, 63))
        return m
    area = params.block_size**2
    return cv2.StereoSGBM_create(
        minDisparity=params.min_disparity,
        numDisparities=params.num_disparities,
        blockSize=params.block_size,
        P1=8 * area if params.p1 is None else params.p1,
        P2=32 * area if params.p2 is None else params.p2,
        disp12MaxDiff=params.disp12_max_diff,
        preFilterCap=params.pre_filter_cap,
        uniquenessRatio=params.uniqueness_ratio,
        speckleWindowSize=params.speckle_window_size,
        speckleRange=params.speckle_range,
        mode=_SGBM_MODES[params.mode],
    )


def disparity_px(left: np.ndarray, right: np.ndarray, params: DepthParams) -> np.ndarray:
    """Dense disparity of the left image (SGBM or BM).

    Parameters
    ----------
    left, right : (H, W) uint8 rectified grayscale images of cam0 and cam1.
    params : ``method`` must be ``"sgbm"`` or ``"bm"`` (sparse has no dense map).

    Returns
    -------
    (H, W) float32 disparity (px, sub-pixel to 1/16), NaN where invalid.
    """
    if params.method in ("sparse", "lk", "ncc"):
        raise ConfigError(f"depth.method: {params.method!r} has no dense disparity map "
                          "(use keypoint_disparity_px)")
    _check_pair(left, right)
    raw = _matcher(params).compute(left, right)
    disp = raw.astype(np.float32) / 16.0
    disp[raw <= 16 * params.min_disparity] = np.nan  # OpenCV marks invalid as min_disp - 1
    disp[~(disp > 0)] = np.nan
    return disp


def depth_from_disparity(disparity_px: np.ndarray, fx_px: float, baseline_m: float) -> np.ndarray:
    """Depth along the optical axis, ``fx * baseline / disparity``.

    Parameters
    ----------
    disparity_px : array of disparities (px), any shape; NaN, non-finite or <= 0 is invalid.
    fx_px : focal length (px). baseline_m : stereo baseline (m).

    Returns
    -------
    Array of the same shape, float64 depth (m), NaN where the disparity is invalid.
    """
    if not fx_px > 0 or not baseline_m > 0:
        raise VisionError(f"depth_from_disparity: fx_px={fx_px} and baseline_m={baseline_m} "
                          "must be > 0")
    d = np.asarray(disparity_px, dtype=float)
    valid = np.isfinite(d) & (d > 0)
    out = np.full(d.shape, np.nan)
    out[valid] = fx_px * baseline_m / d[valid]
    return out


def sample_disparity_px(disp_map_px: np.ndarray, uv_px: np.ndarray,
                        radius_px: int = 1, max_spread_px: float = np.inf) -> np.ndarray:
    """Disparity of keypoints read from a dense map.

    Parameters
    ----------
    disp_map_px : (H, W) disparity map, NaN invalid.
    uv_px : (N, 2) pixel positions (column u, row v) in the left image.
    radius_px : median over the valid values of the ``(2r+1)^2`` window at the rounded position.
    max_spread_px : NaN where the window's valid values spread more than this (an edge).

    Returns
    -------
    (N,) float64 disparities (px), NaN where invalid or outside the image.
    """
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    h, w = disp_map_px.shape
    r = int(radius_px)
    u = np.rint(uv[:, 0]).astype(int)
    v = np.rint(uv[:, 1]).astype(int)
    inside = (u >= r) & (u < w - r) & (v >= r) & (v < h - r)
    out = np.full(len(uv), np.nan)
    if not inside.any():
        return out
    offs = np.arange(-r, r + 1)
    rows = v[inside, None, None] + offs[None, :, None]
    cols = u[inside, None, None] + offs[None, None, :]
    win = disp_map_px[rows, cols].reshape(int(inside.sum()), -1).astype(float)
    centre = win[:, win.shape[1] // 2]
    n_valid = np.isfinite(win).sum(axis=1)
    ok = np.isfinite(centre) & (n_valid >= max(1, win.shape[1] // 2))
    med = np.full(len(win), np.nan)
    if ok.any():
        med[ok] = np.nanmedian(win[ok], axis=1)
        spread = np.nanmax(win[ok], axis=1) - np.nanmin(win[ok], axis=1)
        med[np.flatnonzero(ok)[spread > max_spread_px]] = np.nan
    out[inside] = med
    return out


def _parabola_offset(c_m: np.ndarray, c_0: np.ndarray, c_p: np.ndarray) -> np.ndarray:
    """Sub-pixel offset in [-0.5, 0.5] of the extremum of a parabola through 3 samples."""
    denom = c_m - 2.0 * c_0 + c_p
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(np.abs(denom) > 1e-12, 0.5 * (c_m - c_p) / denom, 0.0)
    return np.clip(off, -0.5, 0.5)


def _parabola_offset_1(c_m: np.floating, c_0: np.floating, c_p: np.floating) -> float:
    """:func:`_parabola_offset` of one triple of scores, in their own precision (float32 from
    ``cv2.matchTemplate``): the same value, without the cost of one-element arrays (the row
    search calls it once per keypoint)."""
    denom = c_m - 2.0 * c_0 + c_p
    return float(min(max(0.5 * (c_m - c_p) / denom, -0.5), 0.5)) if abs(denom) > 1e-12 else 0.0


def sparse_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                        params: DepthParams, desc: np.ndarray | None = None,
                        right_uv_px: np.ndarray | None = None,
                        right_desc: np.ndarray | None = None) -> np.ndarray:
    """Disparity at given left keypoints by matching along the rectified row.

    With right-image keypoints and descriptors (``desc``, ``right_uv_px``, ``right_desc``)
    this is :func:`row_match_disparity_px` (fast, ORB-SLAM2's stereo matching); without,
    it is :func:`row_search_disparity_px` (an exhaustive NCC search along the row).
    """
    if desc is not None and right_uv_px is not None and right_desc is not None:
        return row_match_disparity_px(left, right, uv_px, desc, right_uv_px, right_desc, params)
    return row_search_disparity_px(left, right, uv_px, params)


def row_match_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                           desc: np.ndarray, right_uv_px: np.ndarray, right_desc: np.ndarray,
                           params: DepthParams) -> np.ndarray:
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
    _check_pair(left, right)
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
                    params: DepthParams) -> tuple[np.ndarray, np.ndarray]:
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
    d_hi = d_lo + params.num_disparities - 1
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
                params: DepthParams) -> np.ndarray:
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
    off = _parabola_offset(score[rows, j - 1], best, score[rows, j + 1])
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


def row_search_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                            params: DepthParams) -> np.ndarray:
    """Disparity at given left keypoints by an exhaustive NCC search along the rectified row.

    For each keypoint, the ``(2r+1)^2`` left patch at the rounded position (at the keypoint
    itself with ``params.ncc_subpixel``: bilinear samples, as ``cv2.getRectSubPix``) is
    compared with every right patch on the same row, from disparity ``min_disparity`` to
    ``min_disparity + num_disparities - 1`` (those inside the image), by zero-mean
    normalised cross-correlation (``cv2.TM_CCOEFF_NORMED``'s score, flat windows included).
    The best score must exceed ``min_ncc``, lie inside the range and beat the best score
    farther than 1 px away by the ``sparse_uniqueness`` margin; a parabola through the
    scores around the peak gives the sub-pixel disparity. All keypoints are searched at
    once (arrays of shape (N, num_disparities)): 2.4-3.6x faster than one
    ``cv2.matchTemplate`` per keypoint, whose disparities it gives to 0.004 px (float32
    scores) on KITTI and synthetic frames.

    Parameters
    ----------
    left, right : (H, W) uint8 rectified images of cam0 and cam1.
    uv_px : (N, 2) keypoints (u column, v row) in the left image.
    params : matching settings (``patch_radius_px``, ``num_disparities``, ...).

    Returns
    -------
    (N,) float64 disparity (px), NaN where no reliable match was found.
    """
    _check_pair(left, right)
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    if not params.ncc_subpixel:
        uv = np.rint(uv)
    out = _row_search(left, right, uv, params)
    if params.ncc_lr_check_px > 0:
        out[~_left_right_consistent(left, right, uv, out, params)] = np.nan
    return out


def _row_search(left: np.ndarray, right: np.ndarray, uv: np.ndarray,
                params: DepthParams) -> np.ndarray:
    """The row search of :func:`row_search_disparity_px` at (N, 2) positions ``uv`` (px)."""
    h, w = left.shape
    r = params.patch_radius_px
    side = 2 * r + 1
    d_lo, d_hi = params.min_disparity, params.min_disparity + params.num_disparities - 1
    nd = d_hi - d_lo + 1
    out = np.full(len(uv), np.nan)
    u, v = uv[:, 0], uv[:, 1]
    inside = (v >= r) & (v <= h - 1 - r) & (u >= r) & (u <= w - 1 - r)
    # disparities d in [lo, hi] put the right centre u - d at least r px inside the image
    with np.errstate(invalid="ignore"):
        hi = np.minimum(d_hi, np.floor(u - r))
        lo = np.maximum(d_lo, np.ceil(u - (w - 1 - r)))
    ok = inside & (hi - lo >= 2)
    if params.ncc_full_range:
        ok &= hi >= d_hi
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return out
    n_pts, hi, lo = len(idx), hi[idx].astype(int), lo[idx].astype(int)
    # bilinear samples in float32, as cv2.getRectSubPix
    u32, v32 = uv[idx, 0].astype(np.float32), uv[idx, 1].astype(np.float32)
    fu, fv = np.floor(u32), np.floor(v32)
    x0, y0 = fu.astype(int), fv.astype(int)
    a, b = (u32 - fu)[:, None, None], (v32 - fv)[:, None, None]  # float32

    def bilinear(img: np.ndarray, cols: int, col0: np.ndarray) -> np.ndarray:
        """(n_pts, side, cols) float32 samples: rows y0 - r.., columns col0.. (+ a, + b)."""
        win = sliding_window_view(img, (side + 1, cols + 1))[y0 - r, col0].astype(np.float32)
        across = win[:, :, :-1] + a * (win[:, :, 1:] - win[:, :, :-1])
        return across[:, :-1] + b * (across[:, 1:] - across[:, :-1])

    pad = d_hi + r + 1  # the right image padded on the left: every strip is an array slice
    tmpl = bilinear(np.pad(left, ((0, 1), (0, 1)), mode="edge"), side, x0 - r)
    ns = nd + 2 * r  # strip column j is right column u - d_hi - r + j
    strip = bilinear(np.pad(right, ((0, 1), (pad, 1)), mode="edge"), ns, x0 - d_hi - r + pad)
    score = _ncc_along_strip(tmpl, strip)  # (n_pts, nd), index k: disparity d_hi - k
    k = np.arange(nd)[None, :]
    k_lo, k_hi = (d_hi - hi)[:, None], (d_hi - lo)[:, None]
    score[(k < k_lo) | (k > k_hi)] = -np.inf
    rows = np.arange(n_pts)
    kb = np.argmax(score, axis=1)
    best = score[rows, kb]
    bad = ~(best >= params.min_ncc) | (kb == k_lo[:, 0]) | (kb == k_hi[:, 0])
    # the best must beat the best score farther than 1 px away clearly in cost (1 - ncc)
    others = score.copy()
    for dk in (-1, 0, 1):
        others[rows, np.clip(kb + dk, 0, nd - 1)] = -np.inf
    second = others.max(axis=1)
    bad |= (hi - lo + 1 > 3) & \
        ((1.0 - second) < (1.0 - best) * (1.0 + params.sparse_uniqueness) + 1e-3)
    off = _parabola_offset(score[rows, np.maximum(kb - 1, 0)], best,
                           score[rows, np.minimum(kb + 1, nd - 1)])
    disp = (d_hi - kb) - off  # a higher k is a lower disparity
    disp[bad] = np.nan
    out[idx] = disp
    return out


def _ncc_along_strip(tmpl: np.ndarray, strip: np.ndarray) -> np.ndarray:
    """``cv2.TM_CCOEFF_NORMED`` scores of (N, s, s) float32 templates along (N, s, s + J - 1)
    strips -> (N, J) float64, +-1 where rounding puts the correlation just past its bound
    (as OpenCV), 0 where the template or the window is flat (a sum of squared deviations
    below 1e-4 grey levels^2, where OpenCV's score is rounding noise)."""
    n_pts, side, _ = tmpl.shape
    n_pos = strip.shape[2] - side + 1
    n = side * side
    t0 = tmpl - tmpl.mean(axis=(1, 2), keepdims=True, dtype=np.float64).astype(np.float32)
    t_norm = np.sqrt(np.einsum("nij,nij->n", t0, t0, dtype=np.float64))
    cov = np.zeros((n_pts, n_pos), np.float32)
    for j in range(side):  # the zero-mean template makes this the covariance (times n)
        cov += np.einsum("ni,nik->nk", t0[:, :, j], strip[:, :, j:j + n_pos])
    col_sum = strip.sum(axis=1, dtype=np.float64)
    col_sq = np.einsum("nik,nik->nk", strip, strip, dtype=np.float64)
    s_sum = np.zeros((n_pts, n_pos))
    s_sq = np.zeros((n_pts, n_pos))
    for j in range(side):
        s_sum += col_sum[:, j:j + n_pos]
        s_sq += col_sq[:, j:j + n_pos]
    s_norm = np.sqrt(np.maximum(s_sq - s_sum * s_sum / n, 0.0))
    den = s_norm * t_norm[:, None]
    num = cov.astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        score = np.where(np.abs(num) < den, num / den,
                         np.where(np.abs(num) < 1.125 * den, np.sign(num), 0.0))
    score[(s_norm < 1e-2) | (t_norm[:, None] < 1e-2)] = 0.0
    return score


def _left_right_consistent(left: np.ndarray, right: np.ndarray, uv: np.ndarray,
                           disp_px: np.ndarray, params: DepthParams) -> np.ndarray:
    """(N,) True where the right patch of a finite disparity, searched back along the left
    row, lands within ``params.ncc_lr_check_px`` of the keypoint (NaN disparities: True)."""
    h, w = left.shape
    r = params.patch_radius_px
    side = 2 * r + 1
    d_lo, d_hi = params.min_disparity, params.min_disparity + params.num_disparities - 1
    ok = np.ones(len(uv), bool)
    for i in np.flatnonzero(np.isfinite(disp_px)):
        u, v, d = float(uv[i, 0]), float(uv[i, 1]), float(disp_px[i])
        ur = u - d
        hi2 = min(d_hi, int(np.floor(w - 1 - r - ur)))
        lo2 = max(d_lo, int(np.ceil(r - ur)))
        if hi2 - lo2 < 2:
            ok[i] = False
            continue
        tmpl_r = cv2.getRectSubPix(right, (side, side), (ur, v), patchType=cv2.CV_32F)
        strip_l = cv2.getRectSubPix(left, (hi2 - lo2 + 1 + 2 * r, side),
                                    (ur + 0.5 * (hi2 + lo2), v), patchType=cv2.CV_32F)
        back = cv2.matchTemplate(strip_l, tmpl_r, cv2.TM_CCOEFF_NORMED)[0]  # j: lo2 + j
        j = int(np.argmax(back))
        if 0 < j < len(back) - 1:
            j = j + _parabola_offset_1(back[j - 1], back[j], back[j + 1])
        ok[i] = abs(lo2 + j - d) <= params.ncc_lr_check_px
    return ok


def lk_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                    params: DepthParams) -> np.ndarray:
    """Disparity of left keypoints by pyramidal Lucas-Kanade into the right image and back.

    Parameters
    ----------
    left, right : (H, W) uint8 rectified images of cam0 and cam1.
    uv_px : (N, 2) keypoints (u column, v row) in the left image.
    params : ``lk_win_px``, ``lk_levels``, ``lk_fb_max_px``, ``row_band_px`` and the
        disparity range ``[min_disparity, min_disparity + num_disparities)``.

    Returns
    -------
    (N,) float64 disparity ``u_left - u_right`` (px, sub-pixel), NaN where the match failed
    the forward-backward, row or range checks.
    """
    _check_pair(left, right)
    uv = np.asarray(uv_px, dtype=np.float32).reshape(-1, 2)
    out = np.full(len(uv), np.nan)
    if len(uv) == 0:
        return out
    win = (params.lk_win_px, params.lk_win_px)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
    guess = uv.copy()
    guess[:, 0] -= params.min_disparity
    fwd, st, _ = cv2.calcOpticalFlowPyrLK(left, right, uv.reshape(-1, 1, 2),
                                          guess.reshape(-1, 1, 2), winSize=win,
                                          maxLevel=params.lk_levels, criteria=crit,
                                          flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    back, st_b, _ = cv2.calcOpticalFlowPyrLK(right, left, fwd, uv.reshape(-1, 1, 2).copy(),
                                             winSize=win, maxLevel=params.lk_levels,
                                             criteria=crit, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    fwd, back = fwd.reshape(-1, 2).astype(float), back.reshape(-1, 2).astype(float)
    disp = uv[:, 0] - fwd[:, 0]
    w = left.shape[1]
    ok = st.reshape(-1).astype(bool) & st_b.reshape(-1).astype(bool) & \
        (np.sum((back - uv) ** 2, axis=1) < params.lk_fb_max_px ** 2) & \
        (np.abs(fwd[:, 1] - uv[:, 1]) <= params.row_band_px) & \
        (disp >= max(params.min_disparity, 1e-3)) & \
        (disp < params.min_disparity + params.num_disparities) & (fwd[:, 0] >= 0) & \
        (fwd[:, 0] <= w - 1)
    out[ok] = disp[ok]
    return out


def keypoint_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                          params: DepthParams, desc: np.ndarray | None = None,
                          right_uv_px: np.ndarray | None = None,
                          right_desc: np.ndarray | None = None) -> np.ndarray:
    """Disparity of left keypoints with the method of ``params``.

    Dense methods compute the full map then read it with :func:`sample_disparity_px`; the
    sparse method matches only the keypoints (:func:`sparse_disparity_px`, by descriptors
    when the right image's keypoints and descriptors are given); ``"lk"`` tracks them into
    the right image (:func:`lk_disparity_px`); ``"ncc"`` searches each keypoint's row
    (:func:`row_search_disparity_px`).

    Returns
    -------
    (N,) float64 disparities (px), NaN where invalid.
    """
    if params.method == "lk":
        return lk_disparity_px(left, right, uv_px, params)
    if params.method == "ncc":
        return row_search_disparity_px(left, right, uv_px, params)
    if params.method == "sparse":
        return sparse_disparity_px(left, right, uv_px, params, desc, right_uv_px, right_desc)
    disp = disparity_px(left, right, params)
    return sample_disparity_px(disp, uv_px, params.sample_radius_px, params.sample_max_spread_px)
