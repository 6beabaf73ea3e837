"""The VO loop over a drive: frames in order, and how the work is spread over threads.

For each frame ``t`` the left image's keypoints get a 3-D point
(:mod:`odofuse.vision.vo.frame`); each pair ``(t, t+1)`` gets a relative pose
(:mod:`odofuse.vision.vo.pose`). A pair that fails (a black frame, a blur) is not an
error: it is marked failed and the previous relative motion is carried (constant
velocity). ``T_prev_curr`` is the pose of cam0 at ``t+1`` in cam0 at ``t``.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Protocol

import cv2
import numpy as np

from odofuse.core.types import StereoCalib
from odofuse.errors import VisionError
from odofuse.vision.depth import DepthParams
from odofuse.vision.vo.frame import FrameFeatures, frame_features, frame_features_deferred
from odofuse.vision.vo.pose import PairEstimate, estimate_pair, guided
from odofuse.vision.vo.result import VoResult
from odofuse.vision.vo.settings import VoParams

__all__ = ["StereoPairs", "run_vo", "run_vo_on_features"]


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
                 deferred: bool = False) -> Any:  # FrameFeatures, or a call giving them
        left, right = frames.pair(i)
        make = frame_features_deferred if deferred else frame_features
        return make(left, right, calib, vo, depth, detector)

    return run_vo_on_features(len(frames), features, calib, vo, progress, n_threads)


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
                    progress: Callable[[int], None] | None) -> Iterator[PairEstimate]:
    """The estimates of pairs ``(0, 1), ..., (n-2, n-1)``, in order.

    One thread: frame by frame, each pair guided by the previous pair's motion when
    ``vo.features.guided_radius_px > 0``. With ``n_threads > 1`` and the KLT tracker, which tracks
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
            if guided(vo):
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
                      done: Callable[[int], None]) -> Iterator[PairEstimate]:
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
