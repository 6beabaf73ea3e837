"""A keypoint's disparity by the chosen stereo method, and the registry of methods."""

from __future__ import annotations

import numpy as np

from odofuse.vision.depth.bm import BmParams
from odofuse.vision.depth.dense import DenseParams, disparity_px, sample_disparity_px
from odofuse.vision.depth.lk import LkParams, lk_disparity_px
from odofuse.vision.depth.ncc import NccParams, row_search_disparity_px
from odofuse.vision.depth.sgbm import SgbmParams
from odofuse.vision.depth.sparse import SparseParams, sparse_disparity_px

__all__ = ["DepthParams", "DEPTH_METHODS", "keypoint_disparity_px"]

DepthParams = SgbmParams | BmParams | SparseParams | LkParams | NccParams
"""The settings of one stereo method (the ``depth`` config node less its ``method``)."""

DEPTH_METHODS: dict[str, type] = {
    cls.method: cls for cls in (SgbmParams, BmParams, SparseParams, LkParams, NccParams)}
"""Method name (``depth=<name>``) -> its settings class."""


def keypoint_disparity_px(left: np.ndarray, right: np.ndarray, uv_px: np.ndarray,
                          params: DepthParams, desc: np.ndarray | None = None,
                          right_uv_px: np.ndarray | None = None,
                          right_desc: np.ndarray | None = None) -> np.ndarray:
    """Disparity of left keypoints with the method of ``params``.

    Dense methods compute the full map then read it with :func:`sample_disparity_px`;
    ``sparse`` matches only the keypoints (:func:`sparse_disparity_px`, by descriptors when
    the right image's keypoints and descriptors are given); ``lk`` tracks them into the
    right image (:func:`lk_disparity_px`); ``ncc`` searches each keypoint's row
    (:func:`row_search_disparity_px`).

    Returns
    -------
    (N,) float64 disparities (px), NaN where invalid.
    """
    if isinstance(params, LkParams):
        return lk_disparity_px(left, right, uv_px, params)
    if isinstance(params, NccParams):
        return row_search_disparity_px(left, right, uv_px, params)
    if isinstance(params, SparseParams):
        return sparse_disparity_px(left, right, uv_px, params, desc, right_uv_px, right_desc)
    if not isinstance(params, DenseParams):
        raise TypeError(f"keypoint_disparity_px: not a stereo method's settings: {params!r}")
    disp = disparity_px(left, right, params)
    return sample_disparity_px(disp, uv_px, params.sample_radius_px, params.sample_max_spread_px)
