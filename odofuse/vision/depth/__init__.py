"""Stereo disparity and depth on rectified grayscale pairs (OpenCV), one module per method.

Each method has its own frozen settings class (``depth=<method>`` in the config):

- :class:`SgbmParams` (``sgbm``, the thesis's choice): dense semi-global block matching,
  a keypoint's disparity read from the dense map (:mod:`~odofuse.vision.depth.sgbm`);
- :class:`BmParams` (``bm``): dense block matching, faster, with holes;
- :class:`SparseParams` (``sparse``): no dense map; each left keypoint matched by
  descriptor along its rectified row, refined by NCC (the fast VO preset's stereo);
- :class:`LkParams` (``lk``): each left keypoint tracked into the right image by
  pyramidal Lucas-Kanade and back;
- :class:`NccParams` (``ncc``): an exhaustive NCC search along each keypoint's row (the
  KLT VO presets' stereo).

Disparities are in pixels, ``NaN`` where invalid; depth is ``fx * baseline / disparity``
(metres, along the optical axis of cam0).
"""

from __future__ import annotations

from odofuse.vision.depth.bm import BmParams
from odofuse.vision.depth.common import DisparityRange, depth_from_disparity
from odofuse.vision.depth.dense import DenseParams, disparity_px, sample_disparity_px
from odofuse.vision.depth.keypoints import DEPTH_METHODS, DepthParams, keypoint_disparity_px
from odofuse.vision.depth.lk import LkParams, lk_disparity_px
from odofuse.vision.depth.ncc import NccParams, row_search_disparity_px
from odofuse.vision.depth.sgbm import SgbmParams
from odofuse.vision.depth.sparse import (
    SparseParams,
    row_match_disparity_px,
    sparse_disparity_px,
)

__all__ = [
    "DEPTH_METHODS", "DepthParams", "DisparityRange", "DenseParams", "SgbmParams",
    "BmParams", "SparseParams", "LkParams", "NccParams", "disparity_px",
    "depth_from_disparity", "sample_disparity_px", "sparse_disparity_px",
    "row_match_disparity_px", "row_search_disparity_px", "keypoint_disparity_px",
    "lk_disparity_px",
]
