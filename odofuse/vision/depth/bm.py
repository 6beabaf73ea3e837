"""Dense block matching (``cv2.StereoBM``): faster than SGBM, with more holes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import cv2

from odofuse.core.checks import between, check
from odofuse.vision.depth.dense import DenseParams

__all__ = ["BmParams"]


@dataclass(frozen=True)
class BmParams(DenseParams):
    """``depth=bm``: the dense settings (``block_size`` 5..255; ``pre_filter_cap`` is
    clipped to BM's largest, 63)."""

    method: ClassVar[str] = "bm"

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self, "depth", block_size=between(5, 255))

    def matcher(self) -> cv2.StereoMatcher:
        """``cv2.StereoBM`` with these settings."""
        m = cv2.StereoBM.create(numDisparities=self.num_disparities, blockSize=self.block_size)
        m.setMinDisparity(self.min_disparity)
        m.setUniquenessRatio(self.uniqueness_ratio)
        m.setSpeckleWindowSize(self.speckle_window_size)
        m.setSpeckleRange(self.speckle_range)
        m.setDisp12MaxDiff(self.disp12_max_diff)
        m.setPreFilterCap(min(self.pre_filter_cap, 63))
        return m
