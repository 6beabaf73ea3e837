"""Sparse stereo by pyramidal Lucas-Kanade from the left image into the right and back.

Each left keypoint is tracked into the right image (``cv2.calcOpticalFlowPyrLK``, sub-pixel
by construction) and back again; a match must return to within ``fb_max_px``, stay on its
row (``row_band_px``) and fall in the disparity range (VINS-Fusion's stereo matching).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import cv2
import numpy as np

from odofuse.core.checks import above, at_least, check
from odofuse.vision.depth.common import DisparityRange, check_pair

__all__ = ["LkParams", "lk_disparity_px"]


@dataclass(frozen=True)
class LkParams(DisparityRange):
    """``depth=lk``: Lucas-Kanade stereo settings.

    Attributes
    ----------
    win_px : Lucas-Kanade window side (px).
    levels : pyramid levels above the image (disparities up to about
        ``2**levels * win_px / 2`` px are found from a zero initial disparity).
    fb_max_px : largest left-right-left error of a kept match (px).
    row_band_px : largest row difference of a kept match (px).
    """

    method: ClassVar[str] = "lk"
    win_px: int = 21
    levels: int = 3
    fb_max_px: float = 0.5
    row_band_px: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self, "depth", win_px=at_least(3), levels=at_least(0), fb_max_px=above(0.0))


def lk_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                    params: LkParams) -> np.ndarray:
    """Disparity of left keypoints by pyramidal Lucas-Kanade into the right image and back.

    Parameters
    ----------
    left, right : (H, W) uint8 rectified images of cam0 and cam1.
    uv_px : (N, 2) keypoints (u column, v row) in the left image.
    params : the window, pyramid, checks and disparity range.

    Returns
    -------
    (N,) float64 disparity ``u_left - u_right`` (px, sub-pixel), NaN where the match failed
    the forward-backward, row or range checks.
    """
    check_pair(left, right)
    uv = np.asarray(uv_px, dtype=np.float32).reshape(-1, 2)
    out = np.full(len(uv), np.nan)
    if len(uv) == 0:
        return out
    win = (params.win_px, params.win_px)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
    guess = uv.copy()
    guess[:, 0] -= params.min_disparity
    fwd, st, _ = cv2.calcOpticalFlowPyrLK(left, right, uv.reshape(-1, 1, 2),
                                          guess.reshape(-1, 1, 2), winSize=win,
                                          maxLevel=params.levels, criteria=crit,
                                          flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    back, st_b, _ = cv2.calcOpticalFlowPyrLK(right, left, fwd, uv.reshape(-1, 1, 2).copy(),
                                             winSize=win, maxLevel=params.levels,
                                             criteria=crit, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    fwd, back = fwd.reshape(-1, 2).astype(float), back.reshape(-1, 2).astype(float)
    disp = uv[:, 0] - fwd[:, 0]
    w = left.shape[1]
    ok = st.reshape(-1).astype(bool) & st_b.reshape(-1).astype(bool) & \
        (np.sum((back - uv) ** 2, axis=1) < params.fb_max_px ** 2) & \
        (np.abs(fwd[:, 1] - uv[:, 1]) <= params.row_band_px) & \
        (disp >= max(params.min_disparity, 1e-3)) & \
        (disp < params.min_disparity + params.num_disparities) & (fwd[:, 0] >= 0) & \
        (fwd[:, 0] <= w - 1)
    out[ok] = disp[ok]
    return out
