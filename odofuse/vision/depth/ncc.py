"""Stereo by an exhaustive NCC search along the rectified row, at given keypoints.

No dense map and no descriptors: each left keypoint's patch is compared with every right
patch on its row (:func:`row_search_disparity_px`). With a 7 x 7 patch it is the KLT VO
presets' stereo. On KITTI it keeps about 1.4x (06) to 3x (0039) more keypoints than
``depth=lk``, whose 2-D search drifts off the row, and its disparities agree with SGBM's to
a median 0.00-0.03 px where ``lk`` reads 0.05-0.07 px low (a +0.5 % scale error of the VO
on 06).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from odofuse.core.checks import at_least, between, check, require
from odofuse.vision.depth.common import (
    DisparityRange,
    check_pair,
    parabola_offset,
    parabola_offset_1,
)

__all__ = ["PatchParams", "NccParams", "row_search_disparity_px"]


@dataclass(frozen=True)
class PatchParams(DisparityRange):
    """The NCC patch match that ``depth=ncc`` and ``depth=sparse`` share.

    Attributes
    ----------
    patch_radius_px : half side of the matched patch (px).
    min_ncc : smallest normalised cross-correlation accepted.
    uniqueness : row search: the second best cost ``1 - ncc`` (more than 1 px away from the
        best) must exceed the best by this fraction.
    """

    patch_radius_px: int = 5
    min_ncc: float = 0.8
    uniqueness: float = 0.02

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self, "depth", patch_radius_px=at_least(1), min_ncc=between(-1.0, 1.0))


@dataclass(frozen=True)
class NccParams(PatchParams):
    """``depth=ncc``: the row search's settings.

    Attributes
    ----------
    subpixel : sample both patches at the keypoint's sub-pixel position (bilinear) instead
        of its rounded pixel, so the disparity is the keypoint's own.
    full_range : (with ``subpixel``) reject a keypoint whose disparity range does not fit
        in the right image (its match may lie outside, as SGBM's invalid left band).
    lr_check_px : (with ``subpixel``) > 0 searches the matched right patch back along the
        left row and rejects the match when it lands farther than this from the keypoint
        (left-right consistency); 0 disables.
    """

    method: ClassVar[str] = "ncc"
    subpixel: bool = False
    full_range: bool = False
    lr_check_px: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self, "depth", lr_check_px=at_least(0.0))
        require(self.subpixel or not (self.full_range or self.lr_check_px > 0),
                "depth.full_range and depth.lr_check_px need depth.subpixel=true")


def row_search_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                            params: NccParams) -> np.ndarray:
    """Disparity at given left keypoints by an exhaustive NCC search along the rectified row.

    For each keypoint, the ``(2r+1)^2`` left patch at the rounded position (at the keypoint
    itself with ``params.subpixel``: bilinear samples, as ``cv2.getRectSubPix``) is
    compared with every right patch on the same row, from disparity ``min_disparity`` to
    ``min_disparity + num_disparities - 1`` (those inside the image), by zero-mean
    normalised cross-correlation (``cv2.TM_CCOEFF_NORMED``'s score, flat windows included).
    The best score must exceed ``min_ncc``, lie inside the range and beat the best score
    farther than 1 px away by the ``uniqueness`` margin; a parabola through the scores
    around the peak gives the sub-pixel disparity. All keypoints are searched at once
    (arrays of shape (N, num_disparities)): 2.4-3.6x faster than one ``cv2.matchTemplate``
    per keypoint, whose disparities it gives to 0.004 px (float32 scores) on KITTI and
    synthetic frames.

    Parameters
    ----------
    left, right : (H, W) uint8 rectified images of cam0 and cam1.
    uv_px : (N, 2) keypoints (u column, v row) in the left image.
    params : the search settings (``patch_radius_px``, ``num_disparities``, ...).

    Returns
    -------
    (N,) float64 disparity (px), NaN where no reliable match was found.
    """
    check_pair(left, right)
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    if not params.subpixel:
        uv = np.rint(uv)
    out = _row_search(left, right, uv, params)
    if params.lr_check_px > 0:
        out[~_left_right_consistent(left, right, uv, out, params)] = np.nan
    return out


def _row_search(left: np.ndarray, right: np.ndarray, uv: np.ndarray,
                params: NccParams) -> np.ndarray:
    """The row search of :func:`row_search_disparity_px` at (N, 2) positions ``uv`` (px)."""
    h, w = left.shape
    r = params.patch_radius_px
    side = 2 * r + 1
    d_lo, d_hi = params.min_disparity, params.max_disparity
    nd = d_hi - d_lo + 1
    out = np.full(len(uv), np.nan)
    u, v = uv[:, 0], uv[:, 1]
    inside = (v >= r) & (v <= h - 1 - r) & (u >= r) & (u <= w - 1 - r)
    # disparities d in [lo, hi] put the right centre u - d at least r px inside the image
    with np.errstate(invalid="ignore"):
        hi = np.minimum(d_hi, np.floor(u - r))
        lo = np.maximum(d_lo, np.ceil(u - (w - 1 - r)))
    ok = inside & (hi - lo >= 2)
    if params.full_range:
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
        ((1.0 - second) < (1.0 - best) * (1.0 + params.uniqueness) + 1e-3)
    off = parabola_offset(score[rows, np.maximum(kb - 1, 0)], best,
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
                           disp_px: np.ndarray, params: NccParams) -> np.ndarray:
    """(N,) True where the right patch of a finite disparity, searched back along the left
    row, lands within ``params.lr_check_px`` of the keypoint (NaN disparities: True)."""
    h, w = left.shape
    r = params.patch_radius_px
    side = 2 * r + 1
    d_lo, d_hi = params.min_disparity, params.max_disparity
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
        pos = float(j)
        if 0 < j < len(back) - 1:
            pos = j + parabola_offset_1(back[j - 1], back[j], back[j + 1])
        ok[i] = abs(lo2 + pos - d) <= params.lr_check_px
    return ok
