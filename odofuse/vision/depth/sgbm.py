"""Dense semi-global block matching (``cv2.StereoSGBM``), the thesis's stereo."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import cv2

from odofuse.core.checks import check, one_of
from odofuse.vision.depth.dense import DenseParams

__all__ = ["SgbmParams", "SGBM_MODES"]

SGBM_MODES = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "sgbm_3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}


@dataclass(frozen=True)
class SgbmParams(DenseParams):
    """``depth=sgbm``: the dense settings and SGBM's own.

    Attributes
    ----------
    p1, p2 : smoothness penalties; ``None`` gives ``8 * block_size**2`` and
        ``32 * block_size**2`` (OpenCV's recommended values for one channel).
    mode : ``"sgbm"`` (5 directions), ``"hh"`` (8 directions, full DP), ``"sgbm_3way"``,
        ``"hh4"``.
    """

    method: ClassVar[str] = "sgbm"
    p1: int | None = None
    p2: int | None = None
    mode: str = "sgbm_3way"

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self, "depth", mode=one_of(*SGBM_MODES))

    def matcher(self) -> cv2.StereoMatcher:
        """``cv2.StereoSGBM`` with these settings."""
        area = self.block_size**2
        return cv2.StereoSGBM.create(
            minDisparity=self.min_disparity,
            numDisparities=self.num_disparities,
            blockSize=self.block_size,
            P1=8 * area if self.p1 is None else self.p1,
            P2=32 * area if self.p2 is None else self.p2,
            disp12MaxDiff=self.disp12_max_diff,
            preFilterCap=self.pre_filter_cap,
            uniquenessRatio=self.uniqueness_ratio,
            speckleWindowSize=self.speckle_window_size,
            speckleRange=self.speckle_range,
            mode=SGBM_MODES[self.mode],
        )
