"""Frame-to-frame stereo visual odometry, the thesis's recipe (ch. 3) and beyond.

For each frame ``t`` the left image's keypoints are detected and described (SIFT, the
thesis's detector; ORB for the fast preset), or tracked from ``t-1`` by pyramidal
Lucas-Kanade with re-detection of Shi-Tomasi corners (KLT, as VISO2 and VINS-Fusion; the
pipeline's default ``vo=klt_f2f`` detects fresh corners in every frame and tracks each into
the next frame only), and given a disparity by the chosen stereo method
(:mod:`odofuse.vision.depth`), hence a 3-D point in cam0 at ``t``. Each pair ``(t, t+1)``
gets a relative pose by P3P-RANSAC and a refinement (:mod:`~odofuse.vision.vo.pose`).

Modules: :mod:`~odofuse.vision.vo.settings` (the settings, one part per stage),
:mod:`~odofuse.vision.vo.frame` (one frame's features), :mod:`~odofuse.vision.vo.pose`
(one pair's pose), :mod:`~odofuse.vision.vo.schedule` (the loop over a drive and its
threads), :mod:`~odofuse.vision.vo.result` (:class:`VoResult`).
"""

from __future__ import annotations

from odofuse.vision.vo.frame import (
    FrameFeatures,
    empty_frame_features,
    frame_features,
    frame_features_deferred,
)
from odofuse.vision.vo.pose import PairEstimate, estimate_pair, estimate_pose_pnp
from odofuse.vision.vo.result import VoResult
from odofuse.vision.vo.schedule import StereoPairs, run_vo, run_vo_on_features
from odofuse.vision.vo.settings import (
    FEATURES,
    REFINEMENTS,
    DescriptorFeatures,
    FeatureParams,
    KltFeatures,
    LmRefine,
    NoRefine,
    OrbFeatures,
    PnpParams,
    PointParams,
    RefineParams,
    SiftFeatures,
    StereoBaRefine,
    VoParams,
)

__all__ = ["VoParams", "SiftFeatures", "OrbFeatures", "KltFeatures", "DescriptorFeatures",
           "FeatureParams", "PnpParams", "NoRefine", "LmRefine", "StereoBaRefine",
           "RefineParams", "PointParams", "FEATURES", "REFINEMENTS", "VoResult", "run_vo",
           "run_vo_on_features", "empty_frame_features", "estimate_pose_pnp",
           "FrameFeatures", "frame_features", "frame_features_deferred", "estimate_pair",
           "PairEstimate", "StereoPairs"]
