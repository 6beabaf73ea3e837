"""Scoring a run's sensor models against ground truth (pure maths over trajectories)."""

from __future__ import annotations

from collections.abc import Mapping

from odofuse.core.consistency import PositionCovariance, consistency_figures
from odofuse.core.faults import FaultParams, window_errors
from odofuse.core.metrics import (
    KITTI_SEGMENT_LENGTHS_M,
    POSITION_KEYS,
    associate_by_time,
    common_frame_rms,
    standard_metrics,
)
from odofuse.core.types import Trajectory

__all__ = ["ASSOCIATION_MAX_DIFF_S", "EVO_REFERENCE", "evo_commands", "score_models"]

ASSOCIATION_MAX_DIFF_S = 0.02
"""Largest time difference (s) at which a model's pose is paired with a truth pose."""
EVO_REFERENCE = "trajectories/ground_truth.tum.txt"
"""The ground truth as written in a run folder: the truth the figures are scored against."""


def score_models(tracks: Mapping[str, Trajectory], gt: Trajectory | None,
                 windows: FaultParams, t0_s: float,
                 extra: Mapping[str, float] | None = None,
                 rpe_delta_frames: int = 1,
                 kitti_lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M,
                 covariances: Mapping[str, PositionCovariance] | None = None,
                 truth_orientation: bool = True,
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
    covariances : model -> its position covariance on its track's poses (same world and
        body); those models get ``nees_pos_mean`` and ``pos_3sigma_coverage``
        (:func:`~odofuse.core.consistency.consistency_figures`).
    truth_orientation : False where ``gt`` holds positions only: no figure that needs its
        orientation is computed (``standard_metrics(orientation=False)``).
    """
    models: dict[str, dict[str, float]] = {}
    pairs = {}
    for model, traj in tracks.items():
        figures: dict[str, float] = dict(extra or {})
        if gt is not None:
            est, ref = associate_by_time(traj, gt, max_diff_s=ASSOCIATION_MAX_DIFF_S)
            pairs[model] = (est, ref)
            figures.update(standard_metrics(est, ref, rpe_delta_frames=rpe_delta_frames,
                                            kitti_lengths_m=kitti_lengths_m,
                                            orientation=truth_orientation))
            figures.update(window_errors(est, ref, windows, t0_s))
            if covariances and covariances.get(model) is not None:
                figures.update(consistency_figures(traj, covariances[model], gt,
                                                   ASSOCIATION_MAX_DIFF_S))
        models[model] = figures
    common, n_common = common_frame_rms(pairs)
    for model, rms in common.items():
        models[model]["position_rms_common_m"] = rms
        models[model]["n_common_frames"] = float(n_common)
    return models


def evo_commands(vertical_axis: int, rpe_delta_frames: int = 1,
                 truth_orientation: bool = True) -> dict[str, str]:
    """The evo command that reproduces each figure of :func:`score_models` from a run folder.

    Each command is run in the run folder, with ``{model}`` replaced by the model's name; it
    reads the written files (``trajectories/ground_truth.tum.txt`` and
    ``trajectories/<model>.tum.txt``, paired by time as the scoring pairs them), and the figure
    is the statistic its key names (``rmse``; ``mean``, ``median``, ``max``).

    Parameters
    ----------
    vertical_axis : the world axis along gravity (1 for camera worlds, 2 for z-up worlds, as
        :func:`~odofuse.core.metrics.infer_vertical_axis`): the 2-D figures drop it.
    rpe_delta_frames : the RPE frame delta the figures were computed with.
    truth_orientation : False for a reference of positions only: the figures that need its
        orientation (not computed) get no command.

    Returns
    -------
    figure key -> command line (``evo_ape`` / ``evo_rpe``, TUM files).
    """
    plane = "".join("xyz"[a] for a in range(3) if a != vertical_axis)
    files = (f"tum {EVO_REFERENCE} trajectories/{{model}}.tum.txt"
             f" --t_max_diff {ASSOCIATION_MAX_DIFF_S}")
    ape, rpe = f"evo_ape {files}", f"evo_rpe {files}"
    flat = f" --project_to_plane {plane}"
    delta = f" --delta {int(rpe_delta_frames)} --delta_unit f"
    out = {k: ape for k in ("ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m",
                            "position_rms_m")}
    out.update({"ate_rmse_2d_m": ape + flat, "position_rms_2d_m": ape + flat,
                "orientation_rms_rad": ape + " -r angle_rad",
                "ate_origin_rmse_m": ape + " --align_origin"})
    for mode, flags in (("se3", " -a"), ("sim3", " -a -s")):
        out[f"ate_{mode}_rmse_m"] = ape + flags
        out[f"ate_{mode}_rmse_2d_m"] = ape + flags + flat
        out[f"ate_{mode}_rot_rmse_deg"] = ape + flags + " -r angle_deg"
    out["rpe_trans_rmse_m"] = rpe + delta + " -r trans_part"
    out["rpe_rot_rmse_deg"] = rpe + delta + " -r angle_deg"
    if not truth_orientation:
        return {k: v for k, v in out.items() if k in POSITION_KEYS}
    return out
