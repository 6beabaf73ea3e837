"""Segment errors of the KITTI odometry devkit (``evaluate_odometry.cpp``), op for op.

Pure numpy, no I/O. The pair ``est``, ``ref`` is associated by index, as in
:mod:`odofuse.core.metrics`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from odofuse.core.metrics import check_pair
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError

__all__ = ["KITTI_SEGMENT_LENGTHS_M", "KittiSegmentErrors", "kitti_segment_errors"]

KITTI_SEGMENT_LENGTHS_M: tuple[float, ...] = (100, 200, 300, 400, 500, 600, 700, 800)


@dataclass(frozen=True)
class KittiSegmentErrors:
    """Per-segment errors of the KITTI odometry devkit (``calcSequenceErrors``).

    Attributes
    ----------
    first_frame, last_frame : (M,) segment ends (indices).
    length_m : (M,) nominal segment length (m).
    t_err_per_m : (M,) translation error / length (m/m).
    r_err_rad_per_m : (M,) rotation error / length (rad/m).
    speed_mps : (M,) ``len / (0.1 * num_frames)`` as the devkit (10 Hz assumed).
    """

    first_frame: np.ndarray
    last_frame: np.ndarray
    length_m: np.ndarray
    t_err_per_m: np.ndarray
    r_err_rad_per_m: np.ndarray
    speed_mps: np.ndarray
    precision: Literal["float32", "float64"] = "float32"

    def _mean(self, err: np.ndarray) -> float:
        if not len(err):
            return float("nan")
        if self.precision == "float32":  # saveStats: float sum, float division
            return float(np.cumsum(err, dtype=np.float32)[-1] / np.float32(len(err)))
        return float(np.mean(err))

    @property
    def t_err_pct(self) -> float:
        """Mean translation error over all segments, % (NaN without segments)."""
        return self._mean(self.t_err_per_m) * 100.0

    @property
    def r_err_deg_per_100m(self) -> float:
        """Mean rotation error over all segments, deg per 100 m (NaN without segments)."""
        return self._mean(self.r_err_rad_per_m) * 100.0 * 180.0 / np.pi

    def by_length(self) -> dict[float, tuple[float, float]]:
        """``{length_m: (t_err_pct, r_err_deg_per_100m)}`` averaged per segment length."""
        out = {}
        for L in np.unique(self.length_m):
            m = self.length_m == L
            out[float(L)] = (
                float(self.t_err_per_m[m].mean() * 100.0),
                float(self.r_err_rad_per_m[m].mean() * 100.0 * 180.0 / np.pi),
            )
        return out


def _devkit_distances_f32(p_m: np.ndarray) -> np.ndarray:
    """``trajectoryDistances``: cumulative path length in C ``float``, op for op as the
    devkit (``float dx = ...; dist[i-1] + sqrt(dx*dx + dy*dy + dz*dz)``)."""
    d = (p_m[:-1] - p_m[1:]).astype(np.float32)
    step = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    return np.concatenate([np.zeros(1, np.float32), np.cumsum(step, dtype=np.float32)])


def kitti_segment_errors(
    est: Trajectory,
    ref: Trajectory,
    lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M,
    step_size: int = 10,
    precision: Literal["float32", "float64"] = "float32",
) -> KittiSegmentErrors:
    """Segment errors exactly as the KITTI devkit's ``evaluate_odometry.cpp``.

    For every ``first_frame = 0, 10, 20, ...`` and every length, ``last_frame`` is the
    first frame whose accumulated reference distance (C ``float``, as the devkit) exceeds
    ``dist[first] + len``; the error pose is ``inv(inv(est_a) est_b) @ (inv(ref_a) ref_b)``
    (the devkit's order; its inverse has the same angle and translation norm), rotation error
    ``acos(clip(0.5 (trace(R) - 1), -1, 1))``, translation error ``||t||``, both divided by
    ``len``. Segments whose end falls past the last frame are skipped.

    ``precision="float32"`` (default) reproduces the devkit's C ``float`` arithmetic of the
    per-segment errors and of the final average (``saveStats``), so the numbers equal the
    devkit's to float rounding; ``"float64"`` computes them in double (``acos`` in float
    near 1 is only good to about 3e-4 rad, so double is more accurate: the two differ by
    about 0.03 % on KITTI 00). Segment selection always uses the devkit's float distances.
    """
    check_pair(est, ref)
    dist = _devkit_distances_f32(ref.p_world_m)
    first = np.arange(0, len(ref), step_size)
    lens32 = np.asarray(lengths_m, dtype=np.float32)
    thr = dist[first][:, None] + lens32[None, :]  # float + float in float, as the devkit
    last = np.searchsorted(dist, thr, side="right")  # first index with dist > thr
    a, li = np.nonzero(last < len(ref))
    fa, lb = first[a], last[a, li]
    length = lens32[li].astype(float)
    T_est, T_ref = est.T_world_body, ref.T_world_body
    # general inverses (Matrix::inv), as the devkit: file poses are not exactly orthonormal
    d_ref = np.linalg.inv(T_ref[fa]) @ T_ref[lb]
    d_est = np.linalg.inv(T_est[fa]) @ T_est[lb]
    E = np.linalg.inv(d_est) @ d_ref
    if precision == "float32":
        r_err, t_err = _devkit_errors_f32(E)
        t_per_m = (t_err / lens32[li]).astype(float)
        r_per_m = (r_err / lens32[li]).astype(float)
    elif precision == "float64":
        cos = 0.5 * (E[:, 0, 0] + E[:, 1, 1] + E[:, 2, 2] - 1.0)
        t_per_m = np.linalg.norm(E[:, :3, 3], axis=1) / length
        r_per_m = np.arccos(np.clip(cos, -1.0, 1.0)) / length
    else:
        raise OdofuseError(f"kitti_segment_errors: precision {precision!r} (float32, float64)")
    return KittiSegmentErrors(
        first_frame=fa,
        last_frame=lb,
        length_m=length,
        t_err_per_m=t_per_m,
        r_err_rad_per_m=r_per_m,
        speed_mps=length / (0.1 * (lb - fa + 1)),
        precision=precision,
    )


def _devkit_errors_f32(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``rotationError`` / ``translationError`` of the devkit in C ``float``: (M,) each."""
    a, b, c = (E[:, k, k].astype(np.float32) for k in range(3))
    d = (0.5 * ((a + b + c).astype(float) - 1.0)).astype(np.float32)
    r_err = np.arccos(np.clip(d, np.float32(-1.0), np.float32(1.0)))
    dx, dy, dz = (E[:, k, 3].astype(np.float32) for k in range(3))
    t_err = np.sqrt(dx * dx + dy * dy + dz * dz)
    return r_err, t_err
