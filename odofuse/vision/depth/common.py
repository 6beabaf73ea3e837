"""What every stereo method shares: the disparity range, image checks, depth from disparity.

Disparities are in pixels, ``NaN`` where invalid; depth is ``fx * baseline / disparity``
(metres, along the optical axis of cam0).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, ClassVar, TypeVar

import numpy as np

from odofuse.core.checks import above, all_of, check, multiple_of
from odofuse.errors import VisionError

__all__ = ["DisparityRange", "check_pair", "depth_from_disparity", "parabola_offset",
           "parabola_offset_1"]

_P = TypeVar("_P", bound="DisparityRange")


@dataclass(frozen=True)
class DisparityRange:
    """The disparity range every stereo method searches.

    Attributes
    ----------
    num_disparities : search range (px), a positive multiple of 16.
    min_disparity : smallest disparity searched (px).
    """

    method: ClassVar[str] = ""
    num_disparities: int = 128
    min_disparity: int = 0

    def __post_init__(self) -> None:
        check(self, "depth", num_disparities=all_of(above(0), multiple_of(16)))

    @property
    def max_disparity(self) -> int:
        """The largest disparity searched (px)."""
        return self.min_disparity + self.num_disparities - 1

    def with_(self: _P, **changes: Any) -> _P:
        """A copy with some fields changed (validated)."""
        return replace(self, **changes)


def check_pair(left: np.ndarray, right: np.ndarray) -> None:
    """Raise :class:`VisionError` unless both images are (H, W) uint8 of one size."""
    for name, img in (("left", left), ("right", right)):
        if img.ndim != 2 or img.dtype != np.uint8:
            raise VisionError(f"{name} image must be (H, W) uint8, got {img.shape} {img.dtype}")
    if left.shape != right.shape:
        raise VisionError(f"stereo images differ in size: {left.shape} vs {right.shape}")


def depth_from_disparity(disparity_px: np.ndarray, fx_px: float, baseline_m: float) -> np.ndarray:
    """Depth along the optical axis, ``fx * baseline / disparity``.

    Parameters
    ----------
    disparity_px : array of disparities (px), any shape; NaN, non-finite or <= 0 is invalid.
    fx_px : focal length (px). baseline_m : stereo baseline (m).

    Returns
    -------
    Array of the same shape, float64 depth (m), NaN where the disparity is invalid.
    """
    if not fx_px > 0 or not baseline_m > 0:
        raise VisionError(f"depth_from_disparity: fx_px={fx_px} and baseline_m={baseline_m} "
                          "must be > 0")
    d = np.asarray(disparity_px, dtype=float)
    valid = np.isfinite(d) & (d > 0)
    out = np.full(d.shape, np.nan)
    out[valid] = fx_px * baseline_m / d[valid]
    return out


def parabola_offset(c_m: np.ndarray, c_0: np.ndarray, c_p: np.ndarray) -> np.ndarray:
    """Sub-pixel offset in [-0.5, 0.5] of the extremum of a parabola through 3 samples."""
    denom = c_m - 2.0 * c_0 + c_p
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(np.abs(denom) > 1e-12, 0.5 * (c_m - c_p) / denom, 0.0)
    return np.clip(off, -0.5, 0.5)


def parabola_offset_1(c_m: np.floating, c_0: np.floating, c_p: np.floating) -> float:
    """:func:`parabola_offset` of one triple of scores, in their own precision (float32 from
    ``cv2.matchTemplate``): the same value, without the cost of one-element arrays (the row
    search calls it once per keypoint)."""
    denom = c_m - 2.0 * c_0 + c_p
    return float(min(max(0.5 * (c_m - c_p) / denom, -0.5), 0.5)) if abs(denom) > 1e-12 else 0.0
