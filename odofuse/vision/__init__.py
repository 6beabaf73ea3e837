"""odofuse.vision: depth, VO and image I/O; with the synthetic drive's renderer
(:mod:`odofuse.sim.render`) the only code that imports OpenCV."""

from __future__ import annotations

__all__ = ["set_opencv_threads"]


def set_opencv_threads(n: int) -> None:
    """Limit OpenCV's worker threads of this process to ``n`` (>= 1)."""
    import cv2

    cv2.setNumThreads(int(n))
