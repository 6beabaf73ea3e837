"""The relative pose of one frame pair: matching, P3P-RANSAC, refinement, checks.

1. the keypoints at ``t`` that have a usable 3-D point are matched to those at ``t+1``:
   by descriptor (Lowe's ratio test, optionally mutual best) against all keypoints or, with
   ``vo.features.guided_radius_px > 0``, only against those within a window around the
   point's projection by the previous relative motion (constant velocity, as ORB-SLAM's
   tracking), falling back to all keypoints when that fails; KLT keypoints by track id;
2. 3-D points at ``t`` with a depth in ``vo.points``' range (and, with ``vo.points.far``
   other than ``drop``, those beyond it) and their matched 2-D keypoints at ``t+1`` go to
   ``cv2.solvePnPRansac`` (``vo.pnp``): this gives ``T_curr_prev``;
3. the RANSAC pose is refined on all inliers, or on the near ones when far points took
   part (``vo.refine``): ``lm`` runs ``cv2.solvePnPRefineLM``; ``stereo_ba`` a two-frame
   stereo bundle adjustment (pose and inlier points, reprojection in the left and right
   images of both frames, Huber loss), which also uses the depth measured at ``t+1``. With
   ``vo.points.far=bearing`` the far inliers then join by their epipolar distances
   (:func:`odofuse.core.pose_refine.refine_near_points_far_bearings`); the pair's
   reprojection RMS and covariance are those of the near inliers;
4. a pair with too few matches or inliers, or too long a step, fails.

RANSAC draws from OpenCV's RNG, which is re-seeded from ``vo.pnp.seed`` before each pair,
so a run is deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from odofuse.core.geometry import inv_T, make_T
from odofuse.core.pnp_covariance import pnp_covariance
from odofuse.core.pose_refine import epipolar_distance_px, refine_near_points_far_bearings
from odofuse.core.types import StereoCalib
from odofuse.vision._features import match, match_guided, match_ids, mutual_check
from odofuse.vision._stereo_ba import StereoObs, refine_stereo_ba
from odofuse.vision.vo.frame import FrameFeatures
from odofuse.vision.vo.settings import (
    PNP_FLAGS,
    DescriptorFeatures,
    KltFeatures,
    LmRefine,
    StereoBaRefine,
    VoParams,
)

__all__ = ["PairEstimate", "estimate_pose_pnp", "estimate_pair", "guided"]


def guided(vo: VoParams) -> bool:
    """Whether pairs are matched by projection first (``vo.features.guided_radius_px > 0``)."""
    return isinstance(vo.features, DescriptorFeatures) and vo.features.guided_radius_px > 0


@dataclass(frozen=True)
class PairEstimate:
    """One pair's pose (None when the pair failed) and statistics (see :class:`VoResult`)."""

    T_prev_curr: np.ndarray | None
    n_matches: int
    n_inliers: int
    reproj_rms_px: float
    cov_prev_curr: np.ndarray | None = None  # (6, 6), see VoResult.cov_prev_curr


def _split_far(inliers: np.ndarray, far: np.ndarray | None, min_inliers: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """``(near, far)`` inliers when far points took part (``far``: (M,) bool over all points)
    and at least ``min_inliers`` are near; otherwise all of them and none (every inlier
    then counts as a 3-D point)."""
    if far is not None:
        near = ~far[inliers]
        if np.count_nonzero(near) >= min_inliers:
            return inliers[near], inliers[~near]
    return inliers, np.zeros(0, dtype=int)


def estimate_pose_pnp(p_prev_m: np.ndarray, uv_curr_px: np.ndarray, K: np.ndarray,
                      vo: VoParams, far: np.ndarray | None = None,
                      uv_prev_px: np.ndarray | None = None
                      ) -> tuple[np.ndarray | None, np.ndarray]:
    """P3P-RANSAC pose of the current camera from 3-D points of the previous one.

    Parameters
    ----------
    p_prev_m : (M, 3) points in cam0 at ``t`` (m). uv_curr_px : (M, 2) their pixels at ``t+1``.
    K : (3, 3) intrinsics. vo : the settings (``vo.pnp``, ``vo.refine``, ``vo.points.far``).
    far : (M,) bool, the points beyond the depth limit (``vo.points.far`` other than
        ``"drop"``), or None (all points are near).
    uv_prev_px : (M, 2) the points' pixels at ``t`` (``vo.points.far="bearing"``).

    Returns
    -------
    ``(T_curr_prev, inliers)``: the (4, 4) pose of cam0 at ``t`` in cam0 at ``t+1`` (None when
    RANSAC fails) and the (K,) indices of the inliers. With ``vo/refine=lm`` the pose is
    refined on the inliers by ``cv2.solvePnPRefineLM``; with ``vo.refine.inlier_ratio > 0``, the
    inliers whose reprojection error exceeds that multiple of their median are dropped and
    the pose is refined again on the rest (these are the returned inliers). With ``far``,
    the refinement uses the near inliers (when at least ``vo.pnp.min_inliers``) and, with
    ``"bearing"``, the far inliers' epipolar distances; the returned inliers are the near
    ones followed by the far ones whose epipolar distance is within the RANSAC threshold.
    """
    obj = np.ascontiguousarray(p_prev_m, dtype=np.float64).reshape(-1, 1, 3)
    img = np.ascontiguousarray(uv_curr_px, dtype=np.float64).reshape(-1, 1, 2)
    Kc = np.asarray(K, dtype=np.float64)
    if len(obj) < 4:
        return None, np.zeros(0, dtype=int)
    pnp, refine = vo.pnp, vo.refine
    cv2.setRNGSeed(pnp.seed)
    ok, rvec, tvec, inl = cv2.solvePnPRansac(
        obj, img, Kc, None, iterationsCount=pnp.iterations,
        reprojectionError=pnp.reprojection_error_px, confidence=pnp.confidence,
        flags=PNP_FLAGS[pnp.solver])
    if not ok or inl is None or len(inl) < 4:
        return None, np.zeros(0, dtype=int)
    inliers, far_inl = _split_far(inl.reshape(-1).astype(int), far, pnp.min_inliers)
    if isinstance(refine, LmRefine):
        rvec, tvec = cv2.solvePnPRefineLM(obj[inliers], img[inliers], Kc, None, rvec, tvec)
        if refine.inlier_ratio > 0 and len(inliers) >= 2 * pnp.min_inliers:
            proj, _ = cv2.projectPoints(obj[inliers], rvec, tvec, Kc, None)
            r_px = np.linalg.norm(proj.reshape(-1, 2) - img[inliers].reshape(-1, 2), axis=1)
            tight = inliers[r_px <= refine.inlier_ratio * np.median(r_px)]
            if len(tight) >= pnp.min_inliers:
                inliers = tight
                rvec, tvec = cv2.solvePnPRefineLM(obj[inliers], img[inliers], Kc, None,
                                                  rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    T = make_T(R, tvec.reshape(3))
    if len(far_inl) and vo.points.far == "bearing" and uv_prev_px is not None:
        uv_curr = img.reshape(-1, 2)
        T = refine_near_points_far_bearings(T, obj[inliers].reshape(-1, 3), uv_curr[inliers],
                                            uv_prev_px[far_inl], uv_curr[far_inl], Kc)
        d = epipolar_distance_px(T, uv_prev_px[far_inl], uv_curr[far_inl], Kc)
        inliers = np.concatenate([inliers, far_inl[np.abs(d) <= pnp.reprojection_error_px]])
    return T, inliers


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
    f = vo.features
    if isinstance(f, KltFeatures):
        ab = match_ids(prev.feats.desc[idx], curr.feats.desc)
        return np.column_stack([idx[ab[:, 0]], ab[:, 1]]) if len(ab) else ab
    binary = f.binary
    if T_prev_curr_guess is not None:
        T_cp = inv_T(T_prev_curr_guess)
        p = prev.p_cam0_m[idx] @ T_cp[:3, :3].T + T_cp[:3, 3]
        uvw = p @ np.asarray(K, dtype=float).T
        with np.errstate(divide="ignore", invalid="ignore"):
            uv_pred = np.where(p[:, 2:3] > 0.1, uvw[:, :2] / uvw[:, 2:3], np.nan)
        max_d = np.inf if f.max_descriptor_distance is None else f.max_descriptor_distance
        ab = match_guided(uv_pred, prev.feats.desc[idx], curr.feats.uv_px, curr.feats.desc,
                          f.guided_radius_px, f.ratio, max_d)
        return np.column_stack([idx[ab[:, 0]], ab[:, 1]]) if len(ab) else ab
    ab = match(prev.feats.desc[idx], curr.feats.desc, binary, f.ratio, False)
    if not len(ab):
        return ab
    ab = np.column_stack([idx[ab[:, 0]], ab[:, 1]])
    return mutual_check(ab, prev.feats.desc, curr.feats.desc, binary) if f.mutual else ab


def estimate_pair(prev: FrameFeatures, curr: FrameFeatures, calib: StereoCalib,
                  vo: VoParams, T_prev_curr_guess: np.ndarray | None = None) -> PairEstimate:
    """Relative pose of one frame pair; ``T_prev_curr`` None when the pair fails.

    ``T_prev_curr_guess`` (the previous pair's motion) enables guided matching when
    ``vo.features.guided_radius_px > 0``; a guided attempt that fails or keeps fewer than
    ``vo.features.guided_min_inliers`` inliers is redone against all keypoints.
    """
    f = vo.features
    if isinstance(f, DescriptorFeatures) and f.guided_radius_px > 0 and \
            T_prev_curr_guess is not None:
        est = _estimate_pair(prev, curr, calib, vo, T_prev_curr_guess)
        if est.T_prev_curr is not None and est.n_inliers >= f.guided_min_inliers:
            return est
    return _estimate_pair(prev, curr, calib, vo, None)


def _estimate_pair(prev: FrameFeatures, curr: FrameFeatures, calib: StereoCalib,
                   vo: VoParams, T_prev_curr_guess: np.ndarray | None) -> PairEstimate:
    fail = PairEstimate(None, 0, 0, np.nan)
    pnp = vo.pnp
    if len(prev.feats) < pnp.min_matches or len(curr.feats) < pnp.min_matches:
        return fail
    z = prev.p_cam0_m[:, 2]
    limit_m = vo.depth_limit_m(calib.baseline_m)
    with np.errstate(invalid="ignore"):
        usable = np.isfinite(z) & (z >= vo.points.min_depth_m)
        if vo.points.far == "drop":
            usable &= z <= limit_m
    ab = _match_pair(prev, curr, usable, vo, calib.K, T_prev_curr_guess)
    n_matches = len(ab)
    if n_matches < pnp.min_matches:
        return PairEstimate(None, n_matches, 0, np.nan)
    p_prev = prev.p_cam0_m[ab[:, 0]]
    uv_curr = curr.feats.uv_px[ab[:, 1]]
    far = None if vo.points.far == "drop" else p_prev[:, 2] > limit_m
    T_cp, inl = estimate_pose_pnp(p_prev, uv_curr, calib.K, vo, far,
                                  prev.feats.uv_px[ab[:, 0]])
    if T_cp is None or len(inl) < pnp.min_inliers:
        return PairEstimate(None, n_matches, len(inl), np.nan)
    n_inliers = len(inl)
    inl = _split_far(inl, far, pnp.min_inliers)[0]  # the 3-D points the distance rests on
    if isinstance(vo.refine, StereoBaRefine):
        a, b = ab[inl, 0], ab[inl, 1]
        T_cp, _ = refine_stereo_ba(
            T_cp, p_prev[inl], StereoObs(prev.feats.uv_px[a], prev.disp_px[a]),
            StereoObs(curr.feats.uv_px[b], curr.disp_px[b]), calib.K, calib.baseline_m,
            huber_px=vo.refine.huber_px, max_nfev=vo.refine.max_nfev)
    rms = _reproj_rms(T_cp, p_prev[inl], uv_curr[inl], calib.K)
    T_pc = inv_T(T_cp)
    if not np.all(np.isfinite(T_pc)) or np.linalg.norm(T_pc[:3, 3]) > pnp.max_step_m:
        return PairEstimate(None, n_matches, n_inliers, np.nan)
    cov = pnp_covariance(T_pc, p_prev[inl], uv_curr[inl], calib.K)
    return PairEstimate(T_pc, n_matches, n_inliers, rms, cov)

