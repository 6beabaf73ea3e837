"""Frame-to-frame stereo visual odometry, the thesis's recipe (ch. 3) and beyond.

For each frame ``t`` the left image's keypoints are detected and described once (SIFT for
``VoParams()``, the thesis's detector; ORB for the fast preset), or tracked from ``t-1`` by
pyramidal Lucas-Kanade with re-detection of Shi-Tomasi corners (``detector="klt"``, as
VISO2 and VINS-Fusion; the pipeline's default, :meth:`VoParams.klt_f2f`, detects fresh
corners in every frame and tracks each into the next frame only), and given a disparity
(dense SGBM map, sparse row matching for the fast preset, an NCC search along the row for
the KLT presets), hence a 3-D point in cam0 at ``t``. For each pair ``(t, t+1)``:

1. match the descriptors of the keypoints at ``t`` that have a usable 3-D point to those at
   ``t+1`` (Lowe's ratio test, optionally mutual best): against all keypoints, or (fast
   preset, ``guided_radius_px > 0``) only against those within a window around the point's
   projection by the previous relative motion (constant velocity, as ORB-SLAM's tracking),
   falling back to all keypoints when that fails; KLT keypoints are matched by track id;
2. 3-D points at ``t`` with a valid depth in ``[min_depth_m, max_depth_m]`` and their matched
   2-D keypoints at ``t+1`` go to ``cv2.solvePnPRansac`` with P3P hypotheses (4 points per
   hypothesis) and inliers by reprojection error: this gives ``T_curr_prev``;
3. **beyond** the thesis, the RANSAC pose is refined on all inliers: ``"lm"`` runs
   ``cv2.solvePnPRefineLM`` (default); ``"stereo_ba"`` runs a two-frame stereo bundle
   adjustment (pose and inlier points, reprojection in the left and right images of both
   frames, Huber loss), which also uses the depth measured at ``t+1`` and removes most of the
   bias of noisy stereo depth;
4. a pair with too few matches or inliers (a black frame, a blur) is not an error: it is
   marked failed and the previous relative motion is carried (constant velocity).

``T_prev_curr`` is the pose of cam0 at ``t+1`` in cam0 at ``t`` (``inv(T_curr_prev)``).
RANSAC draws from OpenCV's RNG, which is re-seeded from ``VoParams.seed`` before each pair,
so a run is deterministic.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any, Literal, Protocol

import cv2
import numpy as np

from odofuse.core.geometry import chain_relative, inv_T, make_T
from odofuse.core.pnp_covariance import pnp_covariance
from odofuse.core.types import StereoCalib
from odofuse.errors import ConfigError, VisionError
from odofuse.vision._features import (
    Features,
    KltTracker,
    detect,
    empty_features,
    make_detector,
    match,
    match_guided,
    match_ids,
    mutual_check,
)
from odofuse.vision._stereo_ba import StereoObs, refine_stereo_ba, triangulate_rectified
from odofuse.vision.depth import DepthParams, keypoint_disparity_px

__all__ = ["VoParams", "VoResult", "run_vo", "run_vo_on_features", "empty_frame_features",
           "estimate_pose_pnp", "FrameFeatures",
           "frame_features", "frame_features_deferred", "estimate_pair"]

_PNP_FLAGS = {
    "P3P": cv2.SOLVEPNP_P3P,
    "AP3P": cv2.SOLVEPNP_AP3P,
    "ITERATIVE": cv2.SOLVEPNP_ITERATIVE,
    "SQPNP": cv2.SOLVEPNP_SQPNP,
    "EPNP": cv2.SOLVEPNP_EPNP,
}


@dataclass(frozen=True)
class VoParams:
    """Visual odometry settings.

    Attributes
    ----------
    detector : ``"sift"`` (default), ``"orb"`` or ``"klt"`` (Lucas-Kanade tracking with
        Shi-Tomasi re-detection, :class:`odofuse.vision._features.KltTracker`; pair with
        ``depth.method="ncc"`` or ``"lk"``).
    n_features : most keypoints kept per image (0: all, SIFT only).
    ratio : Lowe's ratio test threshold (best / second-best distance).
    mutual : keep a match only when it is also the best match backwards.
    bucket_cell_px, bucket_per_cell : keep the strongest ``bucket_per_cell`` keypoints in each
        square cell (spreads features over the image); 0 disables.
    pnp : RANSAC minimal solver: ``"P3P"`` (default), ``"AP3P"``, ``"ITERATIVE"``,
        ``"SQPNP"``, ``"EPNP"``.
    reprojection_error_px : RANSAC inlier threshold (px), also the inlier threshold after
        refinement.
    iterations : RANSAC iterations. confidence : RANSAC confidence.
    min_matches : fewer 3-D/2-D matches than this fails the pair.
    min_inliers : fewer RANSAC inliers than this fails the pair.
    refine : ``"none"`` (RANSAC pose), ``"lm"`` (``cv2.solvePnPRefineLM`` on the inliers,
        default) or ``"stereo_ba"`` (two-frame stereo bundle adjustment on the inliers).
    lm_inlier_ratio : > 0 (with ``refine="lm"``): after the LM refinement, drop the inliers
        whose reprojection error exceeds this multiple of the inliers' median and refine
        again (a pair with fewer than ``2 * min_inliers`` inliers keeps them all); 0
        (default) refines once.
    huber_px : robust loss scale of ``stereo_ba`` (px).
    ba_max_nfev : evaluation budget of ``stereo_ba``.
    min_depth_m : 3-D points nearer than this are not used (m).
    max_depth_m : 3-D points farther than this are not used (m); ``None`` (default) means
        ``max_depth_baselines * baseline``.
    max_depth_baselines : the depth limit in stereo baselines when ``max_depth_m`` is None.
        40 is ORB-SLAM2's "close point" rule (``ThDepth``): beyond about 40 baselines a
        one-frame stereo depth is too uncertain to constrain the translation (on KITTI,
        21.5 m, a disparity of 17.7 px). Far keypoints still serve as 2-D matches.
    max_step_m : a relative translation longer than this (m per frame) fails the pair.
    seed : seed of OpenCV's RNG before each pair's RANSAC.
    guided_radius_px : > 0 matches ``t -> t+1`` by projection (ORB-SLAM's constant-velocity
        search): each 3-D point at ``t`` is projected into ``t+1`` with the previous relative
        motion and matched only among the keypoints within this many pixels (a square
        window); 0 (default) matches against all keypoints. The first pair, a pair after a
        failure, and a guided pair that fails or keeps fewer than ``guided_min_inliers``
        inliers are matched against all keypoints.
    guided_min_inliers : see ``guided_radius_px``.
    max_descriptor_distance : guided matching rejects a best match farther than this
        (Hamming bits for ORB, L2 for SIFT); ``None`` (default): no limit.
    klt_min_distance_px, klt_quality, klt_win_px, klt_levels, klt_fb_max_px : KLT tracker
        settings: smallest distance between keypoints (px), Shi-Tomasi quality level, LK
        window side (px), pyramid levels, largest forward-backward error (px).
    klt_max_age, klt_err_ratio : opt-in KLT track checks (0: off): end every track after
        ``klt_max_age`` frames, drop a track whose LK residual exceeds ``klt_err_ratio``
        times the frame's median (see :class:`odofuse.vision._features.KltTracker`).
    """

    detector: Literal["sift", "orb", "klt"] = "sift"
    n_features: int = 3000
    ratio: float = 0.8
    mutual: bool = True
    bucket_cell_px: int = 0
    bucket_per_cell: int = 0
    pnp: str = "P3P"
    reprojection_error_px: float = 1.0
    iterations: int = 300
    confidence: float = 0.999
    min_matches: int = 12
    min_inliers: int = 10
    refine: Literal["none", "lm", "stereo_ba"] = "lm"
    lm_inlier_ratio: float = 0.0
    huber_px: float = 1.0
    ba_max_nfev: int = 20
    min_depth_m: float = 1.0
    max_depth_m: float | None = None
    max_depth_baselines: float = 40.0
    max_step_m: float = 5.0
    seed: int = 0
    guided_radius_px: float = 0.0
    guided_min_inliers: int = 30
    max_descriptor_distance: float | None = None
    klt_min_distance_px: float = 10.0
    klt_quality: float = 0.001
    klt_win_px: int = 21
    klt_levels: int = 3
    klt_fb_max_px: float = 0.5
    klt_max_age: int = 0
    klt_err_ratio: float = 0.0

    def __post_init__(self) -> None:
        if self.detector not in ("sift", "orb", "klt"):
            raise ConfigError(f"vo.detector: unknown {self.detector!r} (sift, orb, klt)")
        if self.pnp not in _PNP_FLAGS:
            raise ConfigError(f"vo.pnp: unknown {self.pnp!r} ({', '.join(_PNP_FLAGS)})")
        if self.refine not in ("none", "lm", "stereo_ba"):
            raise ConfigError(f"vo.refine: unknown {self.refine!r} (none, lm, stereo_ba)")
        if self.n_features < 0 or (self.detector != "sift" and self.n_features == 0):
            raise ConfigError(f"vo.n_features: must be > 0 (>= 0 for SIFT), got {self.n_features}")
        if self.klt_win_px < 3 or self.klt_levels < 0 or not self.klt_fb_max_px > 0 or \
                not 0 < self.klt_quality < 1 or self.klt_min_distance_px < 1:
            raise ConfigError("vo.klt_*: need klt_win_px >= 3, klt_levels >= 0, "
                              "klt_fb_max_px > 0, 0 < klt_quality < 1, "
                              "klt_min_distance_px >= 1")
        if not self.lm_inlier_ratio >= 0 or 0 < self.lm_inlier_ratio <= 1:
            raise ConfigError(f"vo.lm_inlier_ratio: must be 0 (off) or > 1, got "
                              f"{self.lm_inlier_ratio}")
        if self.klt_max_age < 0 or not self.klt_err_ratio >= 0:
            raise ConfigError(f"vo.klt_max_age and vo.klt_err_ratio: must be >= 0 (0: off), "
                              f"got {self.klt_max_age}, {self.klt_err_ratio}")
        if not 0.0 < self.ratio <= 1.0:
            raise ConfigError(f"vo.ratio: must be in (0, 1], got {self.ratio}")
        if not 0.0 < self.confidence < 1.0:
            raise ConfigError(f"vo.confidence: must be in (0, 1), got {self.confidence}")
        if self.reprojection_error_px <= 0 or self.iterations <= 0:
            raise ConfigError("vo.reprojection_error_px and vo.iterations must be > 0")
        if self.min_inliers < 4 or self.min_matches < 4:
            raise ConfigError("vo.min_inliers and vo.min_matches must be >= 4 (P3P + 1)")
        if self.guided_radius_px < 0 or self.guided_min_inliers < 0:
            raise ConfigError(f"vo.guided_radius_px and vo.guided_min_inliers must be >= 0, "
                              f"got {self.guided_radius_px}, {self.guided_min_inliers}")
        if self.max_descriptor_distance is not None and not self.max_descriptor_distance > 0:
            raise ConfigError(f"vo.max_descriptor_distance: must be > 0 or None, got "
                              f"{self.max_descriptor_distance}")
        hi = np.inf if self.max_depth_m is None else self.max_depth_m
        if not 0.0 <= self.min_depth_m < hi or self.max_depth_baselines <= 0:
            raise ConfigError(f"vo: need 0 <= min_depth_m < max_depth_m and "
                              f"max_depth_baselines > 0, got {self.min_depth_m}, "
                              f"{self.max_depth_m}, {self.max_depth_baselines}")

    @classmethod
    def thesis(cls) -> VoParams:
        """The thesis's recipe: SIFT, ratio test, P3P-RANSAC, no refinement."""
        return cls(mutual=False, refine="none", reprojection_error_px=2.0,
                   max_depth_m=1e6, min_depth_m=0.0)

    def depth_limit_m(self, baseline_m: float) -> float:
        """The largest depth of a usable 3-D point (m) for a rig with this baseline."""
        if self.max_depth_m is not None:
            return float(self.max_depth_m)
        return float(self.max_depth_baselines * baseline_m)

    @classmethod
    def fast(cls) -> VoParams:
        """The fast preset (pair with :meth:`DepthParams.fast`): ORB 3000, no mutual check,
        depth limit 60 baselines (sparse depth gives fewer 3-D points), matching guided by
        the constant-velocity projection within 20 px, LM refinement."""
        return cls(detector="orb", n_features=3000, ratio=0.8, mutual=False,
                   max_depth_baselines=60.0, guided_radius_px=20.0)

    @classmethod
    def klt(cls) -> VoParams:
        """The KLT preset (pair with :meth:`DepthParams.ncc`): up to 1500 keypoints 15 px
        apart tracked by Lucas-Kanade (11 px window) with Shi-Tomasi re-detection, matched by
        track id, P3P-RANSAC, LM refinement (on KITTI 06 LM beat the stereo BA here)."""
        return cls(detector="klt", n_features=1500, klt_min_distance_px=15.0, klt_win_px=11,
                   refine="lm")

    @classmethod
    def klt_dense(cls) -> VoParams:
        """The dense KLT preset (pair with :meth:`DepthParams.ncc_sub`): up to 2000 keypoints
        10 px apart tracked by Lucas-Kanade (9 px window), a track dropped when its LK
        residual exceeds 3x the frame's median, P3P-RANSAC (2 px), LM refinement and a
        second LM pass without the inliers beyond 2x the median reprojection error. About
        half SIFT+SGBM's one-frame error on seven synthetic worlds, but a pitch drift on the
        long synthetic drive (``docs/vo_klt.md``)."""
        return cls(detector="klt", n_features=2000, klt_min_distance_px=10.0, klt_win_px=9,
                   klt_err_ratio=3.0, reprojection_error_px=2.0, lm_inlier_ratio=2.0,
                   refine="lm")

    @classmethod
    def klt_f2f(cls) -> VoParams:
        """The default (pair with :meth:`DepthParams.ncc_sub`): frame-to-frame KLT, as VISO2
        matches. Up to 2000 Shi-Tomasi corners 10 px apart are detected in every frame and
        tracked into the next one only (Lucas-Kanade, 7 px window, forward-backward check;
        a track whose LK residual exceeds 3x the frame's median is dropped), then
        P3P-RANSAC (2 px), LM refinement and a second LM pass without the inliers beyond 2x
        the median reprojection error. A track lives one pair, so no error accumulates in
        it and a corner never slides along a depth edge for long (``docs/vo_klt.md``)."""
        return cls.klt_dense().with_(klt_win_px=7, klt_max_age=1)

    def klt_options(self) -> dict[str, float]:
        """Keyword arguments of :class:`odofuse.vision._features.KltTracker`."""
        return {"min_distance_px": self.klt_min_distance_px, "quality": self.klt_quality,
                "win_px": self.klt_win_px, "levels": self.klt_levels,
                "fb_max_px": self.klt_fb_max_px, "max_age": self.klt_max_age,
                "err_ratio": self.klt_err_ratio}

    def make_detector(self) -> object:
        """A fresh detector (or KLT tracker) for these settings."""
        return make_detector(self.detector, self.n_features, **self.klt_options())

    def with_(self, **changes: object) -> VoParams:
        """A copy with some fields changed (validated)."""
        return replace(self, **changes)


@dataclass(frozen=True)
class VoResult:
    """Frame-to-frame VO over N frames.

    Attributes
    ----------
    T_prev_curr : (N-1, 4, 4) pose of cam0 at ``t+1`` in cam0 at ``t``.
    n_matches : (N-1,) descriptor matches with a valid 3-D point at ``t``.
    n_inliers : (N-1,) RANSAC inliers (0 for a failed pair).
    reproj_rms_px : (N-1,) RMS reprojection error of the inliers at ``t+1`` after refinement
        (px), NaN for a failed pair.
    failed : (N-1,) True where the pair failed and the previous motion was carried.
    cov_prev_curr : (N-1, 6, 6) covariance of each pair's ``[dt (m), phi (rad)]`` in cam0
        axes, ``T_vo = [R exp(phi), t + dt]`` of ``T_prev_curr = [R, t]`` (translation in
        the previous cam0, rotation error right-multiplied), from the reprojection
        Jacobian of the inliers at the refined pose (:mod:`odofuse.core.pnp_covariance`);
        NaN for a failed pair; None where not computed.
    """

    T_prev_curr: np.ndarray
    n_matches: np.ndarray
    n_inliers: np.ndarray
    reproj_rms_px: np.ndarray
    failed: np.ndarray
    cov_prev_curr: np.ndarray | None = None

    def __post_init__(self) -> None:
        T = np.array(self.T_prev_curr, dtype=float).reshape(-1, 4, 4)
        n = len(T)
        arrays = {"n_matches": (self.n_matches, int), "n_inliers": (self.n_inliers, int),
                  "reproj_rms_px": (self.reproj_rms_px, float), "failed": (self.failed, bool)}
        if not np.all(np.isfinite(T)):
            raise VisionError("VoResult: non-finite relative poses")
        T.setflags(write=False)
        object.__setattr__(self, "T_prev_curr", T)
        for name, (value, dtype) in arrays.items():
            arr = np.array(value, dtype=dtype).reshape(-1)
            if len(arr) != n:
                raise VisionError(f"VoResult.{name}: {len(arr)} values for {n} pairs")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.cov_prev_curr is not None:
            cov = np.array(self.cov_prev_curr, dtype=float)
            if cov.shape != (n, 6, 6):
                raise VisionError(f"VoResult.cov_prev_curr: expected ({n}, 6, 6), got "
                                  f"{cov.shape}")
            cov.setflags(write=False)
            object.__setattr__(self, "cov_prev_curr", cov)

    def __len__(self) -> int:
        return len(self.T_prev_curr)

    @property
    def n_failed(self) -> int:
        """Number of failed pairs."""
        return int(self.failed.sum())

    def T_first_cam0(self) -> np.ndarray:
        """(N, 4, 4) chained trajectory: pose of cam0 at each frame in cam0 at frame 0."""
        return chain_relative(self.T_prev_curr)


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
    The depth of KLT tracks in their last frame (``vo.klt_max_age``) is NaN unless
    ``vo.refine="stereo_ba"``: no later pair reads it.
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
    feats = detect(left, det, vo.detector, vo.bucket_cell_px, vo.bucket_per_cell)
    # KLT tracks in their last frame are matched only as a pair's current keypoints, whose
    # depth only the stereo BA reads: their stereo is skipped otherwise
    first = det.n_ended if isinstance(det, KltTracker) and vo.refine != "stereo_ba" else 0
    right_feats = None
    if len(feats) > first and depth.method == "sparse" and vo.detector != "klt":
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


@dataclass(frozen=True)
class _PairEstimate:
    T_prev_curr: np.ndarray | None
    n_matches: int
    n_inliers: int
    reproj_rms_px: float
    cov_prev_curr: np.ndarray | None = None  # (6, 6), see VoResult.cov_prev_curr


def estimate_pose_pnp(p_prev_m: np.ndarray, uv_curr_px: np.ndarray, K: np.ndarray,
                      vo: VoParams) -> tuple[np.ndarray | None, np.ndarray]:
    """P3P-RANSAC pose of the current camera from 3-D points of the previous one.

    Parameters
    ----------
    p_prev_m : (M, 3) points in cam0 at ``t`` (m). uv_curr_px : (M, 2) their pixels at ``t+1``.
    K : (3, 3) intrinsics. vo : RANSAC settings (``pnp``, ``reprojection_error_px``, ...).

    Returns
    -------
    ``(T_curr_prev, inliers)``: the (4, 4) pose of cam0 at ``t`` in cam0 at ``t+1`` (None when
    RANSAC fails) and the (K,) indices of the inliers. With ``refine="lm"`` the pose is refined
    on the inliers by ``cv2.solvePnPRefineLM``; with ``vo.lm_inlier_ratio > 0`` as well, the
    inliers whose reprojection error exceeds that multiple of their median are dropped and
    the pose is refined again on the rest (these are the returned inliers).
    """
    obj = np.ascontiguousarray(p_prev_m, dtype=np.float64).reshape(-1, 1, 3)
    img = np.ascontiguousarray(uv_curr_px, dtype=np.float64).reshape(-1, 1, 2)
    Kc = np.asarray(K, dtype=np.float64)
    if len(obj) < 4:
        return None, np.zeros(0, dtype=int)
    cv2.setRNGSeed(vo.seed)
    ok, rvec, tvec, inl = cv2.solvePnPRansac(
        obj, img, Kc, None, iterationsCount=vo.iterations,
        reprojectionError=vo.reprojection_error_px, confidence=vo.confidence,
        flags=_PNP_FLAGS[vo.pnp])
    if not ok or inl is None or len(inl) < 4:
        return None, np.zeros(0, dtype=int)
    inliers = inl.reshape(-1).astype(int)
    if vo.refine == "lm":
        rvec, tvec = cv2.solvePnPRefineLM(obj[inliers], img[inliers], Kc, None, rvec, tvec)
        if vo.lm_inlier_ratio > 0 and len(inliers) >= 2 * vo.min_inliers:
            proj, _ = cv2.projectPoints(obj[inliers], rvec, tvec, Kc, None)
            r_px = np.linalg.norm(proj.reshape(-1, 2) - img[inliers].reshape(-1, 2), axis=1)
            tight = inliers[r_px <= vo.lm_inlier_ratio * np.median(r_px)]
            if len(tight) >= vo.min_inliers:
                inliers = tight
                rvec, tvec = cv2.solvePnPRefineLM(obj[inliers], img[inliers], Kc, None,
                                                  rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    return make_T(R, tvec.reshape(3)), inliers


def _reproj_rms(T_curr_prev: np.ndarray, p_prev_m: np.ndarray, uv_px: np.ndarray,
                K: np.ndarray) -> float:
    p = p_prev_m @ T_curr_prev[:3, :3].T + T_curr_prev[:3, 3]
    uv = p @ K.T
    uv = uv[:, :2] / uv[:, 2:3]
    return float(np.sqrt(np.mean(np.sum((uv - uv_px) ** 2, axis=1))))


def _match_pair(prev: FrameFeatures, curr: FrameFeatures, usable: np.ndarray,
                vo: VoParams, K: np.ndarray, T_prev_curr_guess: np.ndarray | None) -> np.ndarray:
    """(M, 2) matches ``(i_prev, i_curr)`` whose prev keypoint has a usable 3-D point.

    Guided by projection when ``T_prev_curr_guess`` is given, otherwise against all current
    keypoints. Only the usable queries are matched: the ratio test of a query does not
    depend on the other queries, and the mutual check looks back over all previous
    keypoints, so this gives the matches of all queries that have a usable point.
    """
    idx = np.flatnonzero(usable)
    binary = vo.detector == "orb"
    if vo.detector == "klt":
        ab = match_ids(prev.feats.desc[idx], curr.feats.desc)
        return np.column_stack([idx[ab[:, 0]], ab[:, 1]]) if len(ab) else ab
    if T_prev_curr_guess is not None:
        T_cp = inv_T(T_prev_curr_guess)
        p = prev.p_cam0_m[idx] @ T_cp[:3, :3].T + T_cp[:3, 3]
        uvw = p @ np.asarray(K, dtype=float).T
        with np.errstate(divide="ignore", invalid="ignore"):
            uv_pred = np.where(p[:, 2:3] > 0.1, uvw[:, :2] / uvw[:, 2:3], np.nan)
        max_d = np.inf if vo.max_descriptor_distance is None else vo.max_descriptor_distance
        ab = match_guided(uv_pred, prev.feats.desc[idx], curr.feats.uv_px, curr.feats.desc,
                          vo.guided_radius_px, vo.ratio, max_d)
        return np.column_stack([idx[ab[:, 0]], ab[:, 1]]) if len(ab) else ab
    ab = match(prev.feats.desc[idx], curr.feats.desc, binary, vo.ratio, False)
    if not len(ab):
        return ab
    ab = np.column_stack([idx[ab[:, 0]], ab[:, 1]])
    return mutual_check(ab, prev.feats.desc, curr.feats.desc, binary) if vo.mutual else ab


def estimate_pair(prev: FrameFeatures, curr: FrameFeatures, calib: StereoCalib,
                  vo: VoParams, T_prev_curr_guess: np.ndarray | None = None) -> _PairEstimate:
    """Relative pose of one frame pair; ``T_prev_curr`` None when the pair fails.

    ``T_prev_curr_guess`` (the previous pair's motion) enables guided matching when
    ``vo.guided_radius_px > 0``; a guided attempt that fails or keeps fewer than
    ``vo.guided_min_inliers`` inliers is redone against all keypoints.
    """
    if vo.guided_radius_px > 0 and T_prev_curr_guess is not None:
        est = _estimate_pair(prev, curr, calib, vo, T_prev_curr_guess)
        if est.T_prev_curr is not None and est.n_inliers >= vo.guided_min_inliers:
            return est
    return _estimate_pair(prev, curr, calib, vo, None)


def _estimate_pair(prev: FrameFeatures, curr: FrameFeatures, calib: StereoCalib,
                   vo: VoParams, T_prev_curr_guess: np.ndarray | None) -> _PairEstimate:
    fail = _PairEstimate(None, 0, 0, np.nan)
    if len(prev.feats) < vo.min_matches or len(curr.feats) < vo.min_matches:
        return fail
    z = prev.p_cam0_m[:, 2]
    with np.errstate(invalid="ignore"):
        usable = np.isfinite(z) & (z >= vo.min_depth_m) & \
            (z <= vo.depth_limit_m(calib.baseline_m))
    ab = _match_pair(prev, curr, usable, vo, calib.K, T_prev_curr_guess)
    n_matches = len(ab)
    if n_matches < vo.min_matches:
        return _PairEstimate(None, n_matches, 0, np.nan)
    p_prev = prev.p_cam0_m[ab[:, 0]]
    uv_curr = curr.feats.uv_px[ab[:, 1]]
    T_cp, inl = estimate_pose_pnp(p_prev, uv_curr, calib.K, vo)
    if T_cp is None or len(inl) < vo.min_inliers:
        return _PairEstimate(None, n_matches, len(inl), np.nan)
    if vo.refine == "stereo_ba":
        a, b = ab[inl, 0], ab[inl, 1]
        T_cp, _ = refine_stereo_ba(
            T_cp, p_prev[inl], StereoObs(prev.feats.uv_px[a], prev.disp_px[a]),
            StereoObs(curr.feats.uv_px[b], curr.disp_px[b]), calib.K, calib.baseline_m,
            huber_px=vo.huber_px, max_nfev=vo.ba_max_nfev)
    rms = _reproj_rms(T_cp, p_prev[inl], uv_curr[inl], calib.K)
    T_pc = inv_T(T_cp)
    if not np.all(np.isfinite(T_pc)) or np.linalg.norm(T_pc[:3, 3]) > vo.max_step_m:
        return _PairEstimate(None, n_matches, len(inl), np.nan)
    cov = pnp_covariance(T_pc, p_prev[inl], uv_curr[inl], calib.K)
    return _PairEstimate(T_pc, n_matches, len(inl), rms, cov)


class StereoPairs(Protocol):
    """What :func:`run_vo` reads: ``len(frames)`` and ``frames.pair(i) -> (left, right)``
    uint8 images (e.g. :class:`odofuse.data.sequence.StereoFrames`; vision does not import
    the data layer, which imports vision for image I/O and rendering)."""

    def __len__(self) -> int: ...

    def pair(self, i: int) -> tuple[np.ndarray, np.ndarray]: ...


def run_vo(frames: StereoPairs, calib: StereoCalib, vo: VoParams, depth: DepthParams,
           progress: Callable[[int], None] | None = None, n_threads: int = 1) -> VoResult:
    """Stereo VO over all frames (see the module docstring).

    Parameters
    ----------
    frames : rectified stereo pairs (cam0 left, cam1 right), N >= 2.
    calib : rectified intrinsics and baseline.
    vo, depth : settings.
    progress : called with 1 after each frame is processed (e.g. ``tqdm.update``).
    n_threads : threads of the VO (see :func:`run_vo_on_features`); the result does not
        depend on it. ``frames.pair`` must then be safe to call from several threads.

    Returns
    -------
    :class:`VoResult` with N-1 relative poses; failed pairs carry the previous motion
    (identity before the first success).
    """
    def features(i: int, detector: cv2.Feature2D | None = None,
                 deferred: bool = False) -> FrameFeatures | Callable[[], FrameFeatures]:
        left, right = frames.pair(i)
        make = frame_features_deferred if deferred else frame_features
        return make(left, right, calib, vo, depth, detector)

    return run_vo_on_features(len(frames), features, calib, vo, progress, n_threads)


def empty_frame_features(detector: str) -> FrameFeatures:
    """Features of a frame that yields nothing (a dropped frame): every pair with it fails."""
    return FrameFeatures(empty_features(detector), np.zeros(0), np.zeros((0, 3)))


def _per_thread(vo: VoParams, features: Callable[..., FrameFeatures]
                ) -> Callable[[int], FrameFeatures]:
    """``features(i, detector)`` with one detector per calling thread."""
    local = threading.local()

    def one(i: int) -> FrameFeatures:
        if not hasattr(local, "det"):
            local.det = vo.make_detector()
        return features(i, local.det)

    return one


def _pair_estimates(n: int, features: Callable[..., FrameFeatures], calib: StereoCalib,
                    vo: VoParams, n_threads: int,
                    progress: Callable[[int], None] | None) -> Iterator[_PairEstimate]:
    """The estimates of pairs ``(0, 1), ..., (n-2, n-1)``, in order.

    One thread: frame by frame, each pair guided by the previous pair's motion when
    ``vo.guided_radius_px > 0``. With ``n_threads > 1`` and the KLT tracker, which tracks
    from the previous frame, a second thread computes each frame's stereo while the next
    is tracked (:func:`_klt_depth_aside`). With ``n_threads > 1``, a detector that keeps no state
    between frames (SIFT, ORB; not KLT, which tracks from the previous frame) and unguided
    matching (no pair depends on the one before), a thread pool computes the features of
    up to ``2 * n_threads`` frames ahead and the pairs' poses (OpenCV releases the GIL;
    RANSAC re-seeds OpenCV's per-thread RNG before each pair), so the result is the same
    as with one thread; OpenCV's own threads are set to 1 meanwhile. Guided matching with
    threads computes only the features ahead.
    """
    done = progress or (lambda k: None)
    if n_threads <= 1:
        det = vo.make_detector()
        yield from _sequential_pairs((features(i, det) for i in range(n)), calib, vo, done)
        return
    if vo.detector == "klt":
        yield from _sequential_pairs(_klt_depth_aside(n, features, vo), calib, vo, done)
        return
    one = _per_thread(vo, features)
    ahead = 2 * n_threads
    cv_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # the frames are the parallel unit; OpenCV's own would oversubscribe
    with ThreadPoolExecutor(max_workers=n_threads, thread_name_prefix="vo") as pool:
        queued = deque(pool.submit(one, i) for i in range(min(n, ahead)))
        pairs: deque = deque()
        try:
            if vo.guided_radius_px > 0:
                yield from _sequential_pairs(_in_order(pool, one, queued, n), calib, vo, done)
                return
            prev = None
            for curr in _in_order(pool, one, queued, n):
                if prev is None:
                    done(1)
                else:
                    pairs.append(pool.submit(estimate_pair, prev, curr, calib, vo, None))
                prev = curr
                while pairs and (pairs[0].done() or len(pairs) > ahead):
                    yield pairs.popleft().result()
                    done(1)
            while pairs:
                yield pairs.popleft().result()
                done(1)
        finally:
            for fut in (*queued, *pairs):
                fut.cancel()
            cv2.setNumThreads(cv_threads)


def _klt_depth_aside(n: int, features: Callable[..., Any], vo: VoParams
                     ) -> Iterator[FrameFeatures]:
    """The frames of a KLT tracker in order, each frame's stereo computed by a second
    thread while this one tracks into the next frame (the tracker needs the keypoints of
    the frame before, not their depth), at most one frame ahead. OpenCV keeps its own
    threads (corner detection and LK use them: 1.1-1.2x faster than setting them to 1 here,
    on the default drive, 06 and 0039). The same features as one thread's."""
    det = vo.make_detector()
    pending: deque = deque()
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="vo-depth") as pool:
        try:
            for i in range(n):
                pending.append(pool.submit(features(i, det, deferred=True)))
                if len(pending) > 1:
                    yield pending.popleft().result()
            while pending:
                yield pending.popleft().result()
        finally:
            for fut in pending:
                fut.cancel()


def _in_order(pool: ThreadPoolExecutor, one: Callable[[int], FrameFeatures],
              queued: deque, n: int) -> Iterator[FrameFeatures]:
    """The results of ``queued`` (futures of frames 0, 1, ...) in order, topping the queue
    up with the next frame each time one is taken."""
    nxt = len(queued)
    while queued:
        feats = queued.popleft().result()
        if nxt < n:
            queued.append(pool.submit(one, nxt))
            nxt += 1
        yield feats


def _sequential_pairs(frames: Iterator[FrameFeatures], calib: StereoCalib, vo: VoParams,
                      done: Callable[[int], None]) -> Iterator[_PairEstimate]:
    guess: np.ndarray | None = None  # the previous pair's motion, None after a failure
    prev = None
    for curr in frames:
        if prev is not None:
            est = estimate_pair(prev, curr, calib, vo, guess)
            guess = est.T_prev_curr
            yield est
        done(1)
        prev = curr


def run_vo_on_features(n: int, features: Callable[..., FrameFeatures], calib: StereoCalib,
                       vo: VoParams, progress: Callable[[int], None] | None = None,
                       n_threads: int = 1) -> VoResult:
    """The VO loop over a source of per-frame stereo features (see :func:`run_vo`).

    Parameters
    ----------
    n : number of frames (>= 2).
    features : ``features(i, detector)`` -> :class:`FrameFeatures` of frame ``i``; each frame
        is asked for once (the pipeline's ``depth`` step provides it). It must be safe to
        call from several threads when ``n_threads > 1``. A KLT VO with ``n_threads > 1``
        calls ``features(i, detector, deferred=True)``, which returns a call that gives the
        frame's :class:`FrameFeatures` (:func:`frame_features_deferred`).
    n_threads : threads that compute the per-frame features and the pairs' poses (1: all
        in this thread, in order; see :func:`_pair_estimates`). The result is the same for
        any value.
    """
    if n < 2:
        raise VisionError(f"run_vo: need at least 2 frames, got {n}")
    T_rel = np.empty((n - 1, 4, 4))
    n_matches = np.zeros(n - 1, dtype=int)
    n_inliers = np.zeros(n - 1, dtype=int)
    rms = np.full(n - 1, np.nan)
    failed = np.zeros(n - 1, dtype=bool)
    cov = np.full((n - 1, 6, 6), np.nan)
    last_motion = np.eye(4)
    for k, est in enumerate(_pair_estimates(n, features, calib, vo, n_threads, progress)):
        n_matches[k], n_inliers[k], rms[k] = est.n_matches, est.n_inliers, est.reproj_rms_px
        if est.T_prev_curr is None:
            failed[k] = True
            T_rel[k] = last_motion
        else:
            T_rel[k] = last_motion = est.T_prev_curr
            if est.cov_prev_curr is not None:
                cov[k] = est.cov_prev_curr
    return VoResult(T_rel, n_matches, n_inliers, rms, failed, cov)
