"""Scoring a run's sensor models against ground truth (pure maths over trajectories)."""

from __future__ import annotations

from collections.abc import Mapping

from odofuse.core.faults import FaultParams, window_errors
from odofuse.core.metrics import (
    KITTI_SEGMENT_LENGTHS_M,
    associate_by_time,
    common_frame_rms,
    standard_metrics,
)
from odofuse.core.types import Trajectory

__all__ = ["score_models"]


def score_models(tracks: Mapping[str, Trajectory], gt: Trajectory | None,
                 windows: FaultParams, t0_s: float,
                 extra: Mapping[str, float] | None = None,
                 rpe_delta_frames: int = 1,
                 kitti_lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M,
                 ) -> dict[str, dict[str, float]]:
    """Every model's figures: ``extra``, and against ``gt`` (when there is one) the standard
    metrics, the fault-window errors (windows in seconds from ``t0_s``) and the RMS over the
    frames every model has a pose for (``position_rms_common_m``, ``n_common_frames``).

    Parameters
    ----------
    tracks : model -> trajectory in the world of ``gt``. gt : ground truth or None.
    windows : the fault windows to report errors in. extra : figures added to every model
        (e.g. the reference's own accuracy). rpe_delta_frames, kitti_lengths_m : the RPE
        frame delta and the KITTI segment lengths (m) of :func:`standard_metrics`.
    """
    models: dict[str, dict[str, float]] = {}
    pairs = {}
    for model, traj in tracks.items():
        figures: dict[str, float] = dict(extra or {})
        if gt is not None:
            est, ref = associate_by_time(traj, gt, max_diff_s=0.02)
            pairs[model] = (est, ref)
            figures.update(standard_metrics(est, ref, rpe_delta_frames=rpe_delta_frames,
                                            kitti_lengths_m=kitti_lengths_m))
            figures.update(window_errors(est, ref, windows, t0_s))
        models[model] = figures
    common, n_common = common_frame_rms(pairs)
    for model, rms in common.items():
        models[model]["position_rms_common_m"] = rms
        models[model]["n_common_frames"] = float(n_common)
    return models
