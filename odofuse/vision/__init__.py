"""odofuse.vision: the only package that imports OpenCV (depth, VO, image I/O, rendering)."""

from __future__ import annotations

__all__ = ["set_opencv_threads"]


def set_opencv_threads(n: int) -> None:
    """Limit OpenCV's worker threads of this process to ``n`` (>= 1)."""
    import cv2

    cv2.setNumThreads(int(n))
