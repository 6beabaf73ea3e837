"""Visual odometry settings, one small part per stage.

``vo`` is composed of four parts, each holding only what its stage reads:

- ``vo.features``, one of :class:`SiftFeatures`, :class:`OrbFeatures` (keypoints detected
  and described in every frame, matched by descriptor) or :class:`KltFeatures` (corners
  tracked by Lucas-Kanade, matched by track id);
- ``vo.pnp``, :class:`PnpParams`: the P3P-RANSAC pose and the checks on a pair;
- ``vo.refine``, one of :class:`NoRefine`, :class:`LmRefine`, :class:`StereoBaRefine`;
- ``vo.points``, :class:`PointParams`: which 3-D points are used.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import cv2

from odofuse.core.checks import (
    above,
    any_of,
    at_least,
    between,
    check,
    one_of,
    optional,
    require,
)
from odofuse.vision._features import KltTracker, make_detector

__all__ = ["SiftFeatures", "OrbFeatures", "KltFeatures", "DescriptorFeatures", "PnpParams",
           "NoRefine", "LmRefine", "StereoBaRefine", "PointParams", "VoParams",
           "FeatureParams", "RefineParams", "FEATURES", "REFINEMENTS", "PNP_FLAGS"]

PNP_FLAGS = {
    "P3P": cv2.SOLVEPNP_P3P,
    "AP3P": cv2.SOLVEPNP_AP3P,
    "ITERATIVE": cv2.SOLVEPNP_ITERATIVE,
    "SQPNP": cv2.SOLVEPNP_SQPNP,
    "EPNP": cv2.SOLVEPNP_EPNP,
}


@dataclass(frozen=True)
class DescriptorFeatures:
    """Keypoints detected and described in every frame, matched ``t -> t+1`` by descriptor.

    Attributes
    ----------
    n_features : most keypoints kept per image.
    bucket_cell_px, bucket_per_cell : keep the strongest ``bucket_per_cell`` keypoints in each
        square cell (spreads features over the image); 0 disables.
    ratio : Lowe's ratio test threshold (best / second-best distance).
    mutual : keep a match only when it is also the best match backwards.
    guided_radius_px : > 0 matches ``t -> t+1`` by projection (ORB-SLAM's constant-velocity
        search): each 3-D point at ``t`` is projected into ``t+1`` with the previous relative
        motion and matched only among the keypoints within this many pixels (a square
        window); 0 matches against all keypoints. The first pair, a pair after a failure,
        and a guided pair that fails or keeps fewer than ``guided_min_inliers`` inliers are
        matched against all keypoints.
    guided_min_inliers : see ``guided_radius_px``.
    max_descriptor_distance : guided matching rejects a best match farther than this
        (Hamming bits for ORB, L2 for SIFT); ``None``: no limit.
    """

    detector: ClassVar[str] = ""
    binary: ClassVar[bool] = False
    min_features: ClassVar[int] = 1
    n_features: int = 3000
    bucket_cell_px: int = 0
    bucket_per_cell: int = 0
    ratio: float = 0.8
    mutual: bool = True
    guided_radius_px: float = 0.0
    guided_min_inliers: int = 30
    max_descriptor_distance: float | None = None

    def __post_init__(self) -> None:
        check(self, "vo.features", n_features=at_least(self.min_features),
              bucket_cell_px=at_least(0),
              bucket_per_cell=at_least(0), ratio=between(0.0, 1.0, open_lo=True),
              guided_radius_px=at_least(0.0), guided_min_inliers=at_least(0),
              max_descriptor_distance=optional(above(0.0)))

    def make_detector(self) -> Any:
        """A fresh OpenCV detector for these settings."""
        return make_detector(self.detector, self.n_features)


@dataclass(frozen=True)
class SiftFeatures(DescriptorFeatures):
    """``vo/features=sift``: SIFT keypoints (``n_features`` 0 keeps all)."""

    detector: ClassVar[str] = "sift"
    min_features: ClassVar[int] = 0


@dataclass(frozen=True)
class OrbFeatures(DescriptorFeatures):
    """``vo/features=orb``: ORB keypoints, Hamming matching."""

    detector: ClassVar[str] = "orb"
    binary: ClassVar[bool] = True


@dataclass(frozen=True)
class KltFeatures:
    """``vo/features=klt``: Shi-Tomasi corners tracked by pyramidal Lucas-Kanade with
    re-detection (:class:`odofuse.vision._features.KltTracker`), matched by track id; pair
    with ``depth=ncc`` or ``depth=lk``.

    Attributes
    ----------
    n_features : keypoints kept per frame (tracked + new).
    min_distance_px : smallest distance between keypoints (px).
    quality : Shi-Tomasi quality level.
    win_px : LK window side (px). levels : LK pyramid levels.
    fb_max_px : largest forward-backward error (px).
    max_age, err_ratio : opt-in track checks (0: off): end every track after ``max_age``
        frames, drop a track whose LK residual exceeds ``err_ratio`` times the frame's
        median.
    """

    detector: ClassVar[str] = "klt"
    binary: ClassVar[bool] = False
    n_features: int = 3000
    min_distance_px: float = 10.0
    quality: float = 0.001
    win_px: int = 21
    levels: int = 3
    fb_max_px: float = 0.5
    max_age: int = 0
    err_ratio: float = 0.0

    def __post_init__(self) -> None:
        check(self, "vo.features", n_features=above(0), min_distance_px=at_least(1.0),
              quality=between(0.0, 1.0, open_lo=True, open_hi=True), win_px=at_least(3),
              levels=at_least(0), fb_max_px=above(0.0), max_age=at_least(0),
              err_ratio=at_least(0.0))

    def make_detector(self) -> KltTracker:
        """A fresh tracker for these settings."""
        return KltTracker(self.n_features, min_distance_px=self.min_distance_px,
                          quality=self.quality, win_px=self.win_px, levels=self.levels,
                          fb_max_px=self.fb_max_px, max_age=self.max_age,
                          err_ratio=self.err_ratio)


FeatureParams = SiftFeatures | OrbFeatures | KltFeatures
FEATURES: dict[str, type] = {c.detector: c for c in (SiftFeatures, OrbFeatures, KltFeatures)}
"""Detector name (``vo/features=<name>``) -> its settings class."""


@dataclass(frozen=True)
class PnpParams:
    """``vo.pnp``: the RANSAC pose of a pair and the checks that fail it.

    Attributes
    ----------
    solver : RANSAC minimal solver: ``"P3P"``, ``"AP3P"``, ``"ITERATIVE"``, ``"SQPNP"``,
        ``"EPNP"``.
    reprojection_error_px : RANSAC inlier threshold (px), also the inlier threshold after
        refinement.
    iterations : RANSAC iterations. confidence : RANSAC confidence.
    min_matches : fewer 3-D/2-D matches than this fails the pair.
    min_inliers : fewer RANSAC inliers than this fails the pair.
    max_step_m : a relative translation longer than this (m per frame) fails the pair.
    seed : seed of OpenCV's RNG before each pair's RANSAC.
    """

    solver: str = "P3P"
    reprojection_error_px: float = 1.0
    iterations: int = 300
    confidence: float = 0.999
    min_matches: int = 12
    min_inliers: int = 10
    max_step_m: float = 5.0
    seed: int = 0

    def __post_init__(self) -> None:
        check(self, "vo.pnp", solver=one_of(*PNP_FLAGS), reprojection_error_px=above(0.0),
              iterations=above(0), confidence=between(0.0, 1.0, open_lo=True, open_hi=True),
              min_matches=at_least(4), min_inliers=at_least(4), max_step_m=above(0.0))


@dataclass(frozen=True)
class NoRefine:
    """``vo/refine=none``: the RANSAC pose as it is (the thesis's recipe)."""

    method: ClassVar[str] = "none"


@dataclass(frozen=True)
class LmRefine:
    """``vo/refine=lm``: ``cv2.solvePnPRefineLM`` on the RANSAC inliers.

    Attributes
    ----------
    inlier_ratio : > 0: after the refinement, drop the inliers whose reprojection error
        exceeds this multiple of the inliers' median and refine again (a pair with fewer
        than ``2 * vo.pnp.min_inliers`` inliers keeps them all); 0 refines once.
    """

    method: ClassVar[str] = "lm"
    inlier_ratio: float = 0.0

    def __post_init__(self) -> None:
        check(self, "vo.refine", inlier_ratio=any_of(one_of(0), above(1.0)))


@dataclass(frozen=True)
class StereoBaRefine:
    """``vo/refine=stereo_ba``: a two-frame stereo bundle adjustment of the pose and the
    inlier points (reprojection in the left and right images of both frames), which also
    uses the depth measured at ``t+1``.

    Attributes
    ----------
    huber_px : robust loss scale (px). max_nfev : evaluation budget.
    """

    method: ClassVar[str] = "stereo_ba"
    huber_px: float = 1.0
    max_nfev: int = 20

    def __post_init__(self) -> None:
        check(self, "vo.refine", huber_px=above(0.0), max_nfev=above(0))


RefineParams = NoRefine | LmRefine | StereoBaRefine
REFINEMENTS: dict[str, type] = {c.method: c for c in (NoRefine, LmRefine, StereoBaRefine)}
"""Refinement name (``vo/refine=<name>``) -> its settings class."""


@dataclass(frozen=True)
class PointParams:
    """``vo.points``: the 3-D points at ``t`` that enter a pair's pose.

    Attributes
    ----------
    min_depth_m : points nearer than this are not used (m).
    max_depth_m : points farther than this are not used (m); ``None`` means
        ``max_depth_baselines * baseline``.
    max_depth_baselines : the depth limit in stereo baselines when ``max_depth_m`` is None.
        40 is ORB-SLAM2's "close point" rule (``ThDepth``): beyond about 40 baselines a
        one-frame stereo depth is too uncertain to constrain the translation (on KITTI,
        21.5 m, a disparity of 17.7 px).
    far : what the points beyond the depth limit do. ``"drop"``: nothing. ``"ransac"``: they
        join the RANSAC as 3-D points; the refinement uses the near inliers only.
        ``"bearing"``: as ``"ransac"``, and the far inliers join the refinement as bearings,
        by their distance from the epipolar line
        (:func:`odofuse.core.pose_refine.refine_near_points_far_bearings`): they fix the
        rotation and the direction of travel, the near points alone the distance. Both
        need ``vo/refine=lm`` and fall back to all inliers as 3-D points when fewer than
        ``vo.pnp.min_inliers`` are near.
    """

    min_depth_m: float = 1.0
    max_depth_m: float | None = None
    max_depth_baselines: float = 40.0
    far: str = "drop"

    def __post_init__(self) -> None:
        check(self, "vo.points", min_depth_m=at_least(0.0), max_depth_baselines=above(0.0),
              max_depth_m=optional(above(self.min_depth_m)),
              far=one_of("drop", "ransac", "bearing"))

    def depth_limit_m(self, baseline_m: float) -> float:
        """The largest depth of a usable 3-D point (m) for a rig with this baseline."""
        if self.max_depth_m is not None:
            return float(self.max_depth_m)
        return float(self.max_depth_baselines * baseline_m)


@dataclass(frozen=True)
class VoParams:
    """Visual odometry settings: the four parts (see the module docstring).

    The presets (``conf/vo/<name>.yaml``) are written once, in the config;
    :func:`odofuse.pipeline.presets.vision_preset` builds one as Python objects.
    """

    features: FeatureParams = field(default_factory=SiftFeatures)
    pnp: PnpParams = field(default_factory=PnpParams)
    refine: RefineParams = field(default_factory=LmRefine)
    points: PointParams = field(default_factory=PointParams)

    def __post_init__(self) -> None:
        require(isinstance(self.features, (SiftFeatures, OrbFeatures, KltFeatures)),
                f"vo.features: not a detector's settings: {self.features!r}")
        require(isinstance(self.refine, (NoRefine, LmRefine, StereoBaRefine)),
                f"vo.refine: not a refinement's settings: {self.refine!r}")
        require(self.points.far == "drop" or isinstance(self.refine, LmRefine),
                f"vo.points.far={self.points.far}: needs vo/refine=lm (got "
                f"vo/refine={self.refine.method})")

    @property
    def detector(self) -> str:
        """``"sift"``, ``"orb"`` or ``"klt"``."""
        return self.features.detector

    def depth_limit_m(self, baseline_m: float) -> float:
        """The largest depth of a usable 3-D point (m) for a rig with this baseline."""
        return self.points.depth_limit_m(baseline_m)

    def make_detector(self) -> Any:
        """A fresh detector (or KLT tracker) for these settings."""
        return self.features.make_detector()

    def with_(self, **changes: Any) -> VoParams:
        """A copy with some parts replaced (validated)."""
        return replace(self, **changes)
