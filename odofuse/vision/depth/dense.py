"""Dense disparity maps (SGBM, BM) and reading a keypoint's disparity from one.

The dense methods compute the disparity of every left pixel (:func:`disparity_px`); a
keypoint's disparity is the median of the valid values around it
(:func:`sample_disparity_px`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from odofuse.core.checks import all_of, at_least, check, odd
from odofuse.vision.depth.common import DisparityRange, check_pair

__all__ = ["DenseParams", "disparity_px", "sample_disparity_px"]


@dataclass(frozen=True)
class DenseParams(DisparityRange):
    """What the dense methods share: OpenCV's block-matching settings and the sampling of
    the map at a keypoint.

    Attributes
    ----------
    block_size : matching block side (px), odd.
    disp12_max_diff : left-right consistency tolerance (px), negative disables.
    uniqueness_ratio : margin (percent) by which the best cost must beat the second best.
    speckle_window_size : largest speckle region (px) removed, 0 disables.
    speckle_range : disparity variation within a connected component (px).
    pre_filter_cap : clipping of the prefiltered image.
    sample_radius_px : a keypoint's disparity is the median of the valid values in the
        ``(2r+1)^2`` window around its rounded position (0: that pixel only).
    sample_max_spread_px : reject a keypoint whose window disparities spread (max - min) more
        than this (depth discontinuity); ``inf`` disables.
    """

    block_size: int = 5
    disp12_max_diff: int = 1
    uniqueness_ratio: int = 10
    speckle_window_size: int = 100
    speckle_range: int = 2
    pre_filter_cap: int = 63
    sample_radius_px: int = 1
    sample_max_spread_px: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self, "depth", block_size=all_of(at_least(1), odd()),
              sample_radius_px=at_least(0))

    def matcher(self) -> cv2.StereoMatcher:
        """The OpenCV matcher of these settings (each dense method's own)."""
        raise NotImplementedError


def disparity_px(left: np.ndarray, right: np.ndarray, params: DenseParams) -> np.ndarray:
    """Dense disparity of the left image (SGBM or BM).

    Parameters
    ----------
    left, right : (H, W) uint8 rectified grayscale images of cam0 and cam1.
    params : a dense method's settings (:class:`SgbmParams`, :class:`BmParams`).

    Returns
    -------
    (H, W) float32 disparity (px, sub-pixel to 1/16), NaN where invalid.
    """
    check_pair(left, right)
    raw = params.matcher().compute(left, right)
    disp = raw.astype(np.float32) / 16.0
    disp[raw <= 16 * params.min_disparity] = np.nan  # OpenCV marks invalid as min_disp - 1
    disp[~(disp > 0)] = np.nan
    return disp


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
