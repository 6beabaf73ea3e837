"""One frame's keypoints with stereo depth: detection (or tracking), stereo, triangulation."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from odofuse.core.types import StereoCalib
from odofuse.vision._features import Features, KltTracker, detect, empty_features
from odofuse.vision._stereo_ba import triangulate_rectified
from odofuse.vision.depth import DepthParams, SparseParams, keypoint_disparity_px
from odofuse.vision.vo.settings import DescriptorFeatures, StereoBaRefine, VoParams

__all__ = ["FrameFeatures", "frame_features", "frame_features_deferred",
           "empty_frame_features"]


@dataclass(frozen=True)
class FrameFeatures:
    """Everything the VO keeps of one frame.

    Attributes
    ----------
    feats : left keypoints (u, v) px and descriptors.
    disp_px : (N,) disparity of each keypoint (px), NaN where stereo failed.
    p_cam0_m : (N, 3) 3-D point of each keypoint in cam0 (m), NaN where no depth.
    """

    feats: Features
    disp_px: np.ndarray
    p_cam0_m: np.ndarray


def frame_features(left: np.ndarray, right: np.ndarray, calib: StereoCalib, vo: VoParams,
                   depth: DepthParams, detector: cv2.Feature2D | None = None) -> FrameFeatures:
    """Detect, describe and triangulate the left keypoints of one stereo pair.

    With sparse depth the right image's keypoints are detected too and matched along the row
    (KLT keypoints, which have no descriptors, by the NCC row search). With ``"lk"`` depth the
    left keypoints are tracked into the right image, with ``"ncc"`` their rows are searched.
    The depth of KLT tracks in their last frame (``vo.features.max_age``) is NaN unless
    ``vo/refine=stereo_ba``: no later pair reads it.
    """
    return frame_features_deferred(left, right, calib, vo, depth, detector)()


def frame_features_deferred(left: np.ndarray, right: np.ndarray, calib: StereoCalib,
                            vo: VoParams, depth: DepthParams,
                            detector: cv2.Feature2D | None = None
                            ) -> Callable[[], FrameFeatures]:
    """:func:`frame_features` in two parts: detects (or tracks) now, and returns the rest
    (stereo and triangulation) as a call that another thread may make, in any order
    relative to the next frame's detection: a KLT tracker's next frame needs only this
    frame's keypoints."""
    det = detector if detector is not None else vo.make_detector()
    f = vo.features
    if isinstance(f, DescriptorFeatures):
        feats = detect(left, det, f.detector, f.bucket_cell_px, f.bucket_per_cell)
    else:
        feats = detect(left, det, f.detector)
    # KLT tracks in their last frame are matched only as a pair's current keypoints, whose
    # depth only the stereo BA reads: their stereo is skipped otherwise
    ba = isinstance(vo.refine, StereoBaRefine)
    first = det.n_ended if isinstance(det, KltTracker) and not ba else 0
    right_feats = None
    if len(feats) > first and isinstance(depth, SparseParams) and \
            isinstance(f, DescriptorFeatures):
        right_feats = detect(right, det, vo.detector)

    def rest() -> FrameFeatures:
        disp = np.full(len(feats), np.nan)
        uv = feats.uv_px[first:]
        if right_feats is not None:
            disp[first:] = keypoint_disparity_px(left, right, uv, depth, feats.desc,
                                                 right_feats.uv_px, right_feats.desc)
        elif len(uv):
            disp[first:] = keypoint_disparity_px(left, right, uv, depth)
        p = triangulate_rectified(feats.uv_px, disp, calib.K, calib.baseline_m)
        return FrameFeatures(feats, disp, p)

    return rest

def empty_frame_features(detector: str) -> FrameFeatures:
    """Features of a frame that yields nothing (a dropped frame): every pair with it fails."""
    return FrameFeatures(empty_features(detector), np.zeros(0), np.zeros((0, 3)))

