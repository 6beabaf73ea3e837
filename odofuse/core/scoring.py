"""Scoring a run's sensor models against ground truth (pure maths over trajectories)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from odofuse.core.consistency import PositionCovariance, consistency_figures
from odofuse.core.faults import FaultParams, window_errors
from odofuse.core.kitti_devkit import KITTI_SEGMENT_LENGTHS_M
from odofuse.core.metrics import associate_by_time
from odofuse.core.model_name import ModelName
from odofuse.core.standard_metrics import POSITION_KEYS, standard_metrics
from odofuse.core.thesis_metrics import common_frame_rms
from odofuse.core.types import Trajectory

__all__ = ["ASSOCIATION_MAX_DIFF_S", "EVO_REFERENCE", "ModelScores", "evo_commands",
           "fusion_figures", "init_gps_figures", "merge_records", "score_models"]

ASSOCIATION_MAX_DIFF_S = 0.02
"""Largest time difference (s) at which a model's pose is paired with a truth pose."""
EVO_REFERENCE = "trajectories/ground_truth.tum.txt"
"""The ground truth as written in a run folder: the truth the figures are scored against."""


@dataclass(frozen=True)
class ModelScores:
    """Every model's figures (units in the keys), in the order the models were scored.

    Attributes
    ----------
    figures : model -> figure key -> value.
    """

    figures: Mapping[ModelName, Mapping[str, float]]

    def __getitem__(self, name: ModelName) -> Mapping[str, float]:
        return self.figures[name]

    def __contains__(self, name: object) -> bool:
        return name in self.figures

    def names(self) -> list[ModelName]:
        """The scored models, in order."""
        return list(self.figures)

    def as_dict(self) -> dict[str, dict[str, float]]:
        """``{model text: {figure: value}}`` (``metrics.json`` ``models``)."""
        return {str(name): dict(f) for name, f in self.figures.items()}


def score_models(tracks: Mapping[ModelName, Trajectory], gt: Trajectory | None,
                 windows: FaultParams, t0_s: float,
                 extra: Mapping[str, float] | None = None,
                 rpe_delta_frames: int = 1,
                 kitti_lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M,
                 covariances: Mapping[ModelName, PositionCovariance] | None = None,
                 truth_orientation: bool = True,
                 records: Mapping[ModelName, Mapping[str, float]] | None = None,
                 ) -> ModelScores:
    """Every model's figures: ``extra``, and against ``gt`` (when there is one) the standard
    metrics, the fault-window errors (windows in seconds from ``t0_s``) and the RMS over the
    frames every model has a pose for (``position_rms_common_m``, ``n_common_frames``), then
    the model's ``records``.

    Parameters
    ----------
    tracks : model -> trajectory in the world of ``gt``. gt : ground truth or None.
    windows : the fault windows to report errors in. extra : figures added to every model
        (e.g. the reference's own accuracy). rpe_delta_frames, kitti_lengths_m : the RPE
        frame delta and the KITTI segment lengths (m) of :func:`standard_metrics`.
    covariances : model -> its position covariance on its track's poses (same world and
        body); those models get ``nees_pos_mean``, ``pos_3sigma_coverage`` and
        ``nees_pos_n_eff``
        (:func:`~odofuse.core.consistency.consistency_figures`).
    truth_orientation : False where ``gt`` holds positions only: no figure that needs its
        orientation is computed (``standard_metrics(orientation=False)``).
    records : model -> figures that need no truth (what its estimator recorded:
        :func:`init_gps_figures`, :func:`fusion_figures`, the VO's statistics); a record
        of a model that is not in ``tracks`` is left out.
    """
    models: dict[ModelName, dict[str, float]] = {}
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
    for model, record in (records or {}).items():
        if model in models:
            models[model].update(record)
    return ModelScores(models)


def init_gps_figures(names: Iterable[ModelName], fixes_span_s: float,
                     imu_init_gps_s: float) -> dict[ModelName, dict[str, float]]:
    """``init_gps_s``, the seconds of GPS fixes each model used: a model with GPS uses every
    fix (``fixes_span_s``); one with the IMU and no GPS only those its initial state was
    made from (``imu_init_gps_s``); any other none (vision starts at the true first pose)."""
    return {n: {"init_gps_s": fixes_span_s if n.uses("gps") else
                imu_init_gps_s if n.uses("imu") else 0.0} for n in names}


def fusion_figures(name: ModelName, gps_rejected: int, smoothed: bool,
                   gps_loglik: float | None, pos_rw_m_per_sqrt_s: float | None = None
                   ) -> dict[ModelName, dict[str, float]]:
    """What a fused model's estimator recorded, for its output and its causal track:
    ``gps_rejected`` (fixes the gate refused), ``n_smoother_passes`` (1 where the output is
    smoothed, 0 for the causal track), ``gps_loglik`` (the causal filter's GPS innovation
    log-likelihood, where it fuses GPS) and ``pos_rw_m_per_sqrt_s`` (the position random
    walk estimated from those innovations, where it was)."""
    out = {}
    for track, passes in ((name, float(bool(smoothed))), (name.causal_track(), 0.0)):
        figures = {"gps_rejected": float(gps_rejected), "n_smoother_passes": passes}
        if gps_loglik is not None:
            figures["gps_loglik"] = float(gps_loglik)
        if pos_rw_m_per_sqrt_s is not None:
            figures["pos_rw_m_per_sqrt_s"] = float(pos_rw_m_per_sqrt_s)
        out[track] = figures
    return out


def merge_records(*records: Mapping[ModelName, Mapping[str, float]]
                  ) -> dict[ModelName, dict[str, float]]:
    """Per-model records joined in the order given (a later figure of a model wins)."""
    out: dict[ModelName, dict[str, float]] = {}
    for rec in records:
        for name, figures in rec.items():
            out.setdefault(name, {}).update(figures)
    return out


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
