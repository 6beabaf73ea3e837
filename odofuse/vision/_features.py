"""Keypoint detection, description and matching (OpenCV), private to ``odofuse.vision``."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from odofuse.errors import ConfigError

__all__ = ["Features", "KltTracker", "make_detector", "detect", "match", "match_guided",
           "match_ids", "empty_features", "descriptor_distance", "ratio_test"]


@dataclass(frozen=True)
class Features:
    """Keypoints of one left image.

    Attributes
    ----------
    uv_px : (N, 2) float64 positions (u column, v row) in the left image (px).
    desc : (N, D) descriptors (float32 for SIFT, uint8 for ORB); for the KLT tracker (N, 1)
        int64 track ids (the same id in two frames is the same tracked point).
    """

    uv_px: np.ndarray
    desc: np.ndarray

    def __len__(self) -> int:
        return len(self.uv_px)

    def take(self, idx: np.ndarray) -> Features:
        return Features(self.uv_px[idx], self.desc[idx])


def empty_features(detector: str) -> Features:
    if detector == "klt":
        return Features(np.zeros((0, 2)), np.zeros((0, 1), dtype=np.int64))
    d = 128 if detector == "sift" else 32
    dtype = np.float32 if detector == "sift" else np.uint8
    return Features(np.zeros((0, 2)), np.zeros((0, d), dtype=dtype))


class KltTracker:
    """Keypoints tracked from frame to frame by pyramidal Lucas-Kanade (as VISO2, VINS-Fusion).

    Each call of :meth:`track` with the next left image tracks the previous image's keypoints
    into it (``cv2.calcOpticalFlowPyrLK``, forward-backward check), drops those that fail,
    then tops the set up to ``n_features`` with new Shi-Tomasi corners
    (``cv2.goodFeaturesToTrack``) at least ``min_distance_px`` from every kept track. The
    returned :class:`Features` carry track ids as descriptors: a point keeps its id while it
    is tracked, so matching two consecutive frames is an intersection of ids. The tracker is
    stateful: frames must come in order (``run_vo_on_features`` asks for each frame once, in
    order, and makes one tracker per run).

    Parameters
    ----------
    n_features : keypoints kept per frame (tracked + new).
    min_distance_px : smallest distance between keypoints (px).
    quality : Shi-Tomasi quality level (fraction of the best corner's score).
    win_px : LK window side (px). levels : LK pyramid levels above the image.
    fb_max_px : largest forward-backward error of a kept track (px).
    block_px : Shi-Tomasi block size (px).
    max_age : > 0 ends every track after this many frames: a point tracked into its
        ``max_age``-th frame is still returned there (so the last pair matches it) but not
        tracked further, and new corners take its place; 0 (default) keeps tracks while they
        pass the checks. Long tracks slide (a corner at a depth discontinuity moves with
        neither surface), and each step's error stays in the track.
    err_ratio : > 0 drops a track whose Lucas-Kanade residual (mean absolute intensity
        difference over the window, OpenCV's ``err``) exceeds this multiple of the frame's
        median residual: windows straddling an occlusion edge change appearance between
        frames and have large residuals; 0 (default) keeps them.

    Attributes
    ----------
    n_ended : how many of the last returned keypoints (the first ones) end their track
        there: the next frame will not match them, so nothing needs their depth unless the
        pair's refinement uses the current frame's stereo too.
    """

    def __init__(self, n_features: int = 1500, min_distance_px: float = 10.0,
                 quality: float = 0.001, win_px: int = 21, levels: int = 3,
                 fb_max_px: float = 0.5, block_px: int = 3, max_age: int = 0,
                 err_ratio: float = 0.0) -> None:
        self.n_features = int(n_features)
        self.min_distance_px = float(min_distance_px)
        self.quality = float(quality)
        self.win_px = int(win_px)
        self.levels = int(levels)
        self.fb_max_px = float(fb_max_px)
        self.block_px = int(block_px)
        self.max_age = int(max_age)
        self.err_ratio = float(err_ratio)
        self._img: np.ndarray | None = None
        self._uv = np.zeros((0, 2), np.float32)
        self._ids = np.zeros(0, np.int64)
        self._age = np.zeros(0, np.int64)
        self._next_id = 0
        self.n_ended = 0

    def reset(self) -> None:
        """Forget the previous frame (the next frame starts new tracks only)."""
        self._img = None
        self.n_ended = 0
        self._uv = np.zeros((0, 2), np.float32)
        self._ids = np.zeros(0, np.int64)
        self._age = np.zeros(0, np.int64)

    def _lk(self, img_a: np.ndarray, img_b: np.ndarray,
            uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions in ``img_b``, success flags and residuals of LK from ``img_a``."""
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
        nxt, st, err = cv2.calcOpticalFlowPyrLK(
            img_a, img_b, uv.reshape(-1, 1, 2), None, winSize=(self.win_px, self.win_px),
            maxLevel=self.levels, criteria=criteria)
        return nxt.reshape(-1, 2), st.reshape(-1).astype(bool), err.reshape(-1)

    def track(self, image: np.ndarray) -> Features:
        """Track into the next (H, W) uint8 image and re-detect; see the class docstring."""
        h, w = image.shape
        uv, ids = np.zeros((0, 2), np.float32), np.zeros(0, np.int64)
        age = np.zeros(0, np.int64)
        if self._img is not None and len(self._uv):
            fwd, ok, err = self._lk(self._img, image, self._uv)
            back, ok_b, _ = self._lk(image, self._img, fwd)
            fb = np.sum((back - self._uv) ** 2, axis=1)
            m = 2.0  # margin (px) from the border
            keep = ok & ok_b & (fb < self.fb_max_px ** 2) & (fwd[:, 0] >= m) & \
                (fwd[:, 0] < w - 1 - m) & (fwd[:, 1] >= m) & (fwd[:, 1] < h - 1 - m)
            if self.err_ratio > 0 and keep.any():
                keep &= err <= self.err_ratio * np.median(err[keep])
            uv, ids, age = fwd[keep], self._ids[keep], self._age[keep] + 1
        # tracks in their last frame are returned (the pair into this frame matches them)
        # but not carried on
        alive = age < self.max_age if self.max_age > 0 else np.ones(len(uv), bool)
        ended_uv, ended_ids = uv[~alive], ids[~alive]
        uv, ids, age = uv[alive], ids[alive], age[alive]
        n_new = self.n_features - len(uv)
        if n_new > 0:
            mask = np.full((h, w), 255, np.uint8)
            r = max(int(round(self.min_distance_px)), 1)
            for x, y in np.rint(uv).astype(int):
                cv2.circle(mask, (int(x), int(y)), r, 0, -1)
            new = cv2.goodFeaturesToTrack(image, n_new, self.quality, self.min_distance_px,
                                          mask=mask, blockSize=self.block_px)
            if new is not None and len(new):
                new = new.reshape(-1, 2).astype(np.float32)
                uv = np.concatenate([uv, new])
                ids = np.concatenate([ids, self._next_id + np.arange(len(new))])
                age = np.concatenate([age, np.zeros(len(new), np.int64)])
                self._next_id += len(new)
        self._img, self._uv, self._ids, self._age = image, uv, ids, age
        self.n_ended = len(ended_uv)
        return Features(np.concatenate([ended_uv, uv]).astype(float),
                        np.concatenate([ended_ids, ids]).reshape(-1, 1))


def make_detector(detector: str, n_features: int, **klt: float) -> cv2.Feature2D | KltTracker:
    """A SIFT or ORB detector keeping at most ``n_features`` keypoints (0: no limit for SIFT),
    or a fresh :class:`KltTracker` (``detector="klt"``, options in ``klt``)."""
    if detector == "sift":
        return cv2.SIFT_create(nfeatures=n_features)
    if detector == "orb":
        return cv2.ORB_create(nfeatures=n_features, scaleFactor=1.2, nlevels=8,
                              edgeThreshold=19, patchSize=19, fastThreshold=12)
    if detector == "klt":
        return KltTracker(n_features, **klt)  # type: ignore[arg-type]
    raise ConfigError(f"vo/features: unknown detector {detector!r} (sift, orb, klt)")


def match_ids(ids_a: np.ndarray, ids_b: np.ndarray) -> np.ndarray:
    """(M, 2) index pairs ``(i_a, i_b)`` of equal track ids (KLT features), by ``i_a``."""
    a, b = np.asarray(ids_a).reshape(-1), np.asarray(ids_b).reshape(-1)
    _, ia, ib = np.intersect1d(a, b, assume_unique=True, return_indices=True)
    order = np.argsort(ia)
    return np.column_stack([ia[order], ib[order]]).astype(int)


def _bucket(uv: np.ndarray, response: np.ndarray, image_size: tuple[int, int],
            cell_px: int, per_cell: int) -> np.ndarray:
    """Indices of the ``per_cell`` strongest keypoints in each ``cell_px`` square cell."""
    w, _ = image_size
    cols = (w + cell_px - 1) // cell_px
    cell = (uv[:, 1] // cell_px).astype(int) * cols + (uv[:, 0] // cell_px).astype(int)
    order = np.lexsort((-response, cell))  # by cell, strongest first
    cell_sorted = cell[order]
    start = np.r_[0, np.flatnonzero(np.diff(cell_sorted)) + 1]
    rank = np.arange(len(order)) - np.repeat(start, np.diff(np.r_[start, len(order)]))
    return np.sort(order[rank < per_cell])


def detect(image: np.ndarray, detector: cv2.Feature2D | KltTracker, name: str,
           bucket_cell_px: int = 0, bucket_per_cell: int = 0) -> Features:
    """Detect and describe keypoints of a (H, W) uint8 image; optional bucketing by grid cell.

    A :class:`KltTracker` tracks into the image instead (no bucketing: its minimum distance
    spreads the keypoints).
    """
    if isinstance(detector, KltTracker):
        return detector.track(image)
    kps, desc = detector.detectAndCompute(image, None)
    if desc is None or len(kps) == 0:
        return empty_features(name)
    uv = np.array([k.pt for k in kps], dtype=float)
    if bucket_cell_px > 0 and bucket_per_cell > 0:
        resp = np.array([k.response for k in kps], dtype=float)
        keep = _bucket(uv, resp, (image.shape[1], image.shape[0]), bucket_cell_px,
                       bucket_per_cell)
        uv, desc = uv[keep], desc[keep]
    return Features(uv, desc)


def match(desc_a: np.ndarray, desc_b: np.ndarray, binary: bool, ratio: float,
          mutual: bool) -> np.ndarray:
    """Match descriptors a -> b with Lowe's ratio test (and optionally a mutual check).

    Returns
    -------
    (M, 2) int array of index pairs ``(i_a, i_b)``.
    """
    if len(desc_a) < 2 or len(desc_b) < 2:
        return np.zeros((0, 2), dtype=int)
    norm = cv2.NORM_HAMMING if binary else cv2.NORM_L2
    bf = cv2.BFMatcher(norm)
    knn = bf.knnMatch(desc_a, desc_b, k=2)
    pairs = [(m[0].queryIdx, m[0].trainIdx) for m in knn
             if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    if not pairs:
        return np.zeros((0, 2), dtype=int)
    ab = np.array(pairs, dtype=int)
    return mutual_check(ab, desc_a, desc_b, binary) if mutual else ab


def mutual_check(ab: np.ndarray, desc_a: np.ndarray, desc_b: np.ndarray,
                 binary: bool) -> np.ndarray:
    """The pairs ``(i_a, i_b)`` of ``ab`` whose ``i_a`` is also the nearest of all of
    ``desc_a`` to ``desc_b[i_b]`` (OpenCV's brute-force nearest neighbour).

    Parameters
    ----------
    ab : (M, 2) int index pairs into ``desc_a`` (all of them, not a subset) and ``desc_b``.
    desc_a, desc_b : (Na, D), (Nb, D) descriptors. binary : Hamming (ORB) instead of L2.

    Returns
    -------
    (K, 2) the kept rows of ``ab``, in order.
    """
    if not len(ab):
        return ab
    bf = cv2.BFMatcher(cv2.NORM_HAMMING if binary else cv2.NORM_L2)
    back = bf.match(desc_b[ab[:, 1]], desc_a)
    best_a = np.array([m.trainIdx for m in back], dtype=int)
    return ab[best_a == ab[:, 0]]


def descriptor_distance(desc_a: np.ndarray, ia: np.ndarray, desc_b: np.ndarray,
                        ib: np.ndarray) -> np.ndarray:
    """Distances of the descriptor pairs ``(desc_a[ia[k]], desc_b[ib[k]])``.

    Parameters
    ----------
    desc_a, desc_b : (Na, D), (Nb, D) descriptors; uint8 (binary, ORB) gives the Hamming
        distance (bits), anything else the L2 distance.
    ia, ib : (P,) row indices into ``desc_a`` and ``desc_b``.

    Returns
    -------
    (P,) float64 distances.
    """
    if desc_a.dtype == np.uint8:
        if desc_a.shape[1] % 8 == 0:  # popcount on 64-bit words
            desc_a = np.ascontiguousarray(desc_a).view(np.uint64)
            desc_b = np.ascontiguousarray(desc_b).view(np.uint64)
        x = np.bitwise_count(np.bitwise_xor(np.take(desc_a, ia, axis=0),
                                            np.take(desc_b, ib, axis=0)))
        out = x[:, 0].astype(float)
        for col in range(1, x.shape[1]):  # column adds: faster than sum(axis=1) on few words
            out += x[:, col]
        return out
    diff = np.take(desc_a, ia, axis=0).astype(np.float32) - \
        np.take(desc_b, ib, axis=0).astype(np.float32)
    return np.sqrt(np.einsum("ij,ij->i", diff, diff)).astype(float)


def ratio_test(q: np.ndarray, t: np.ndarray, dist: np.ndarray,
               ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Best candidate of each query that beats its second best by ``ratio`` (Lowe).

    Parameters
    ----------
    q, t : (P,) query and train indices of candidate pairs. dist : (P,) their distances.
    ratio : the best must be below ``ratio`` times the second best (a query with one
        candidate passes; tied bests fail).

    Returns
    -------
    ``(q_best, t_best)``: one pair per accepted query, by increasing query index.
    """
    if len(q) == 0:
        return q[:0], t[:0]
    if np.any(q[1:] < q[:-1]):
        # a stable sort of small non-negative ints is a radix sort in NumPy (int16)
        small = q.min() >= 0 and q.max() < np.iinfo(np.int16).max
        order = np.argsort(q.astype(np.int16) if small else q, kind="stable")
        q, t, dist = q[order], t[order], dist[order]
    starts = np.flatnonzero(np.r_[True, q[1:] != q[:-1]])
    seg = np.cumsum(np.r_[True, q[1:] != q[:-1]]) - 1
    best = np.minimum.reduceat(dist, starts)
    is_best = dist == best[seg]
    n_best = np.add.reduceat(is_best.astype(np.int64), starts)
    second = np.minimum.reduceat(np.where(is_best, np.inf, dist), starts)
    second = np.where(n_best > 1, best, second)
    ok_seg = best < ratio * second
    pick = np.flatnonzero(is_best & ok_seg[seg] & (n_best[seg] == 1))
    return q[pick], t[pick]


def _one_to_one(ab: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Keep, for each train index, only its closest query (ties: the first)."""
    order = np.lexsort((ab[:, 0], dist))
    _, first = np.unique(ab[order, 1], return_index=True)
    return ab[np.sort(order[first])]


def match_guided(uv_pred_px: np.ndarray, desc_a: np.ndarray, uv_b_px: np.ndarray,
                 desc_b: np.ndarray, radius_px: float, ratio: float,
                 max_distance: float = np.inf) -> np.ndarray:
    """Match descriptors a -> b among the b keypoints near each a's predicted position.

    The candidates of query ``i`` are the b keypoints within ``radius_px`` (Chebyshev
    distance, a square window) of ``uv_pred_px[i]`` (ORB-SLAM's search by projection);
    the pairs are found by a k-d tree (``scipy.spatial.cKDTree.sparse_distance_matrix``),
    their descriptor distances in one vectorised pass.

    Parameters
    ----------
    uv_pred_px : (Na, 2) predicted positions of the a keypoints in image b (px); NaN rows
        have no candidate.
    desc_a, desc_b : (Na, D), (Nb, D) descriptors (uint8: Hamming, else L2).
    uv_b_px : (Nb, 2) keypoints of image b (px).
    radius_px : half side of the search window (px).
    ratio : Lowe's ratio among a query's candidates.
    max_distance : descriptor distance above which a best match is rejected.

    Returns
    -------
    (M, 2) int array of index pairs ``(i_a, i_b)``, one-to-one.
    """
    from scipy.spatial import cKDTree

    empty = np.zeros((0, 2), dtype=int)
    finite = np.flatnonzero(np.all(np.isfinite(uv_pred_px), axis=1))
    if len(finite) == 0 or len(uv_b_px) == 0:
        return empty
    pairs = cKDTree(uv_pred_px[finite]).sparse_distance_matrix(
        cKDTree(uv_b_px), radius_px, p=np.inf, output_type="ndarray")
    if len(pairs) == 0:
        return empty
    q = finite[pairs["i"].astype(np.int64)]
    t = pairs["j"].astype(np.int64)
    dist = descriptor_distance(desc_a, q, desc_b, t)
    bq, bt = ratio_test(q, t, dist, ratio)
    ab = np.column_stack([bq, bt]).astype(int)
    if len(ab) == 0:
        return empty
    d_best = descriptor_distance(desc_a, ab[:, 0], desc_b, ab[:, 1])
    keep = d_best <= max_distance
    return _one_to_one(ab[keep], d_best[keep])
