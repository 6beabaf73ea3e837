"""The stereo feature source of the ``depth`` step: keypoints with depth, read on demand.

Dense disparity maps are large and cheap to recompute relative to their storage, so the
pipeline does not cache them: the ``depth`` step hands this lazy, immutable source to the
``vo`` step, whose work reads it frame by frame (only on a ``vo`` cache miss). Injected
vision faults (blackouts: dropped, black or saturated frames) and unreadable frames are
handled here, where the images are read.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from odofuse.errors import DataFormatError

__all__ = ["StereoFeatureSource", "StereoImages"]

log = logging.getLogger("odofuse")


class StereoImages(Protocol):
    """Stereo frames: ``len()``, ``pair(i) -> (left, right)``, ``left(i)`` uint8 images."""

    def __len__(self) -> int: ...

    def pair(self, i: int) -> tuple[np.ndarray, np.ndarray]: ...

    def left(self, i: int) -> np.ndarray: ...


@dataclass(frozen=True)
class StereoFeatureSource:
    """Stereo keypoints with depth per frame, computed on demand.

    Attributes
    ----------
    frames : the stereo frames. calib : their :class:`odofuse.core.types.StereoCalib`.
    depth : :class:`odofuse.vision.depth.DepthParams`.
    fault_frames : (N,) bool, frames inside an injected vision blackout.
    fault_mode : ``"drop"`` (no features), ``"black"`` or ``"saturated"`` images.
    on_bad_frame : ``"error"`` (an unreadable image is a DataFormatError naming the frame)
        or ``"skip"`` (the frame gets no features and is reported as skipped).
    """

    frames: StereoImages
    calib: Any
    depth: Any
    fault_frames: np.ndarray
    fault_mode: str
    on_bad_frame: str = "error"

    def __len__(self) -> int:
        return len(self.frames)

    def _read(self, i: int, both: bool) -> tuple[np.ndarray, np.ndarray] | None:
        """Frame ``i``'s images; None for an unreadable frame under ``on_bad_frame=skip``."""
        try:
            if both:
                return self.frames.pair(i)
            left = self.frames.left(i)
            return left, left
        except DataFormatError as exc:
            if self.on_bad_frame != "skip":
                err = DataFormatError(f"frame {i}: {exc.args[0]} (set "
                                      "faults.vision.on_bad_frame=skip to skip such frames)")
                err.path, err.line = exc.path, exc.line
                raise err from exc
            log.warning("vo: skipping unreadable frame %d: %s", i, exc)
            return None

    def features(self, i: int, vo: Any, detector: Any = None,
                 deferred: bool = False) -> tuple[Any, bool]:
        """``(FrameFeatures, skipped)`` of frame ``i`` under VO settings ``vo``.

        ``skipped`` is True for an unreadable frame skipped under ``on_bad_frame=skip``
        (its features are empty, as for a dropped blackout frame). ``deferred``: a call
        that returns the FrameFeatures instead (``odofuse.vision.vo.frame_features_deferred``).
        """
        from odofuse.vision.vo import empty_frame_features, frame_features_deferred

        def now(feats: Any) -> Any:
            return (lambda: feats) if deferred else feats

        if self.fault_frames[i] and self.fault_mode == "drop":
            return now(empty_frame_features(vo.detector)), False
        images = self._read(i, both=not self.fault_frames[i])
        if images is None:
            return now(empty_frame_features(vo.detector)), True
        left, right = images
        if self.fault_frames[i]:
            value = 0 if self.fault_mode == "black" else 255
            left = right = np.full_like(left, value)
        rest = frame_features_deferred(left, right, self.calib, vo, self.depth, detector)
        return (rest if deferred else rest()), False
