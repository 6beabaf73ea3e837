"""Keypoint detection, description and matching (OpenCV), private to ``odofuse.vision``."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from odofuse.errors import ConfigError

__all__ = ["Features", "make_detector", "detect", "match", "empty_features"]


@dataclass(frozen=True)
class Features:
    """Keypoints of one left image.

    Attributes
    ----------
    uv_px : (N, 2) float64 positions (u column, v row) in the left image (px).
    desc : (N, D) descriptors (float32 for SIFT, uint8 for ORB).
    """

    uv_px: np.ndarray
    desc: np.ndarray

    def __len__(self) -> int:
        return len(self.uv_px)

    def take(self, idx: np.ndarray) -> Features:
        return Features(self.uv_px[idx], self.desc[idx])


def empty_features(detector: str) -> Features:
    d = 128 if detector == "sift" else 32
    dtype = np.float32 if detector == "sift" else np.uint8
    return Features(np.zeros((0, 2)), np.zeros((0, d), dtype=dtype))


def make_detector(detector: str, n_features: int) -> cv2.Feature2D:
    """A SIFT or ORB detector keeping at most ``n_features`` keypoints (0: no limit for SIFT)."""
    if detector == "sift":
        return cv2.SIFT_create(nfeatures=n_features)
    if detector == "orb":
        return cv2.ORB_create(nfeatures=n_features, scaleFactor=1.2, nlevels=8,
                              edgeThreshold=19, patchSize=19, fastThreshold=12)
    raise ConfigError(f"vo.detector: unknown {detector!r} (sift, orb)")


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


def detect(image: np.ndarray, detector: cv2.Feature2D, name: str,
           bucket_cell_px: int = 0, bucket_per_cell: int = 0) -> Features:
    """Detect and describe keypoints of a (H, W) uint8 image; optional bucketing by grid cell."""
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
    if mutual:
        back = bf.match(desc_b[ab[:, 1]], desc_a)
        best_a = np.array([m.trainIdx for m in back], dtype=int)
        ab = ab[best_a == ab[:, 0]]
    return ab
