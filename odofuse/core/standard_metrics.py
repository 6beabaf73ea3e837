"""Every headline figure of one estimate against its reference, and the evaluation settings.

Pure numpy/scipy, no I/O: the evo-style metrics (:mod:`odofuse.core.metrics`), the KITTI
devkit's segment errors (:mod:`odofuse.core.kitti_devkit`) and the thesis's figures
(:mod:`odofuse.core.thesis_metrics`) of one index-associated pair, keys with units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.checks import Rule, above, all_of, at_least, check, finite, one_of
from odofuse.core.kitti_devkit import KITTI_SEGMENT_LENGTHS_M, kitti_segment_errors
from odofuse.core.metrics import (
    align_trajectory,
    ate,
    check_pair,
    drift_pct,
    error_stats,
    heading_error_rad,
    infer_vertical_axis,
    planar_axes,
    position_error_m,
    rpe,
)
from odofuse.core.thesis_metrics import thesis_metrics
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError

__all__ = ["POSITION_KEYS", "MetricsParams", "standard_metrics", "truth_quality"]

POSITION_KEYS: frozenset[str] = frozenset(
    ["n_poses", "path_length_m", "ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m",
     "ate_rmse_2d_m", "position_rms_m", "position_rms_2d_m", "position_err_std_m",
     "position_err_std_2d_m"]
    + [f"ate_{a}_{s}_m" for a in ("se3", "sim3")
       for s in ("rmse", "mean", "median", "std", "min", "max", "rmse_2d")]
    + ["ate_se3_scale", "ate_sim3_scale"])
"""The keys of :func:`standard_metrics` that depend on the reference's positions alone
(its orientation enters no other: the RPE and KITTI segment errors compare motions in the
reference's body frame, the origin alignment and drift turn by its first attitude)."""


def standard_metrics(
    est: Trajectory, ref: Trajectory, vertical_axis: int | None = None,
    rpe_delta_frames: int = 1,
    kitti_lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M,
    orientation: bool = True,
) -> dict[str, float]:
    """Every headline metric of one index-associated pair, keys with units.

    Keys: ``ate_rmse_m`` (no alignment: both in the same world), ``ate_mean_m``,
    ``ate_median_m``, ``ate_max_m``; ``ate_se3_*``, ``ate_sim3_*`` (Umeyama),
    ``ate_origin_rmse_m``; ``ate_rmse_2d_m`` / ``ate_se3_rmse_2d_m`` (ground plane);
    ``rpe_trans_rmse_m``, ``rpe_rot_rmse_deg`` (delta = ``rpe_delta_frames`` frames, evo's
    RPE); ``kitti_t_err_pct``, ``kitti_r_err_deg_per_100m`` over segments of
    ``kitti_lengths_m`` (the devkit's 100-800 m; NaN when the reference path is shorter than
    the shortest); ``drift_pct``; ``path_length_m``; ``n_poses``;
    ``heading_end_error_deg`` (absolute heading error at the last pose,
    :func:`heading_error_rad`: what a drive ends with); and :func:`thesis_metrics`.
    Alignments that are impossible (< 3 poses, collinear) give NaN.
    ``orientation=False`` (a reference of positions only: its rotations are not a truth)
    keeps the :data:`POSITION_KEYS` alone.
    """
    check_pair(est, ref)
    v_axis = infer_vertical_axis(ref) if vertical_axis is None else vertical_axis
    plane = planar_axes(v_axis)
    out: dict[str, float] = {"n_poses": float(len(est)), "path_length_m": ref.path_length_m()}
    e_none = position_error_m(est, ref)
    out["ate_rmse_m"] = float(np.sqrt(np.mean(e_none**2)))
    out["ate_mean_m"], out["ate_median_m"] = float(e_none.mean()), float(np.median(e_none))
    out["ate_max_m"] = float(e_none.max())
    out["ate_rmse_2d_m"] = float(np.sqrt(np.mean(position_error_m(est, ref, plane) ** 2)))
    out["ate_origin_rmse_m"] = ate(est, ref, "origin")["ate_origin_rmse_m"]
    for mode in ("se3", "sim3"):
        try:
            res = ate(est, ref, mode)
            aligned, _ = align_trajectory(est, ref, mode)
            e2d = position_error_m(aligned, ref, plane)
            res[f"ate_{mode}_rmse_2d_m"] = float(np.sqrt(np.mean(e2d**2)))
        except OdofuseError:
            res = {k: float("nan") for k in error_stats(np.zeros(0), f"ate_{mode}", "m")}
            for k in ("rot_rmse_deg", "scale", "rmse_2d_m"):
                res[f"ate_{mode}_{k}"] = float("nan")
        out.update(res)
    if len(est) > rpe_delta_frames:
        r = rpe(est, ref, int(rpe_delta_frames), "frames")
        out["rpe_trans_rmse_m"] = float(np.sqrt(np.mean(r["trans_m"] ** 2)))
        out["rpe_rot_rmse_deg"] = float(np.degrees(np.sqrt(np.mean(r["rot_rad"] ** 2))))
    else:
        out["rpe_trans_rmse_m"] = out["rpe_rot_rmse_deg"] = float("nan")
    seg = kitti_segment_errors(est, ref, tuple(float(x) for x in kitti_lengths_m))
    out["kitti_t_err_pct"] = seg.t_err_pct
    out["kitti_r_err_deg_per_100m"] = seg.r_err_deg_per_100m
    out["drift_pct"] = drift_pct(est, ref)
    out.update(thesis_metrics(est, ref, v_axis))
    end = slice(-1, None)  # the last pose alone
    out["heading_end_error_deg"] = float(np.degrees(abs(
        heading_error_rad(est.slice(end), ref.slice(end), v_axis)[0])))
    if not orientation:
        return {k: v for k, v in out.items() if k in POSITION_KEYS}
    return out


_LENGTH_M = all_of(above(0), finite())
_LENGTHS_M = Rule(lambda v: len(v) > 0 and all(_LENGTH_M.holds(x) for x in v),
                  "a non-empty list of lengths " + _LENGTH_M.says)


@dataclass(frozen=True)
class MetricsParams:
    """Evaluation settings: the RPE frame delta, the KITTI segment lengths (m), and what is
    done with the truth of records a logger filled in (``"drop"``: not scored, a relative
    model anchored at the first real truth; ``"keep"``: scored as the dataset gives it, the
    KITTI benchmark's way)."""

    rpe_delta_frames: int = 1
    kitti_lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M
    filled_truth: str = "drop"

    def __post_init__(self) -> None:
        check(self, "metrics", rpe_delta_frames=at_least(1),
              kitti_lengths_m=_LENGTHS_M, filled_truth=one_of("drop", "keep"))
        object.__setattr__(self, "kitti_lengths_m",
                           tuple(float(x) for x in self.kitti_lengths_m))


def truth_quality(pos_accuracy_m: np.ndarray | None, poor_m: float = 1.0) -> dict[str, float]:
    """How far the reference itself can be trusted: the OXTS's own position accuracy.

    KITTI's ground truth is the OXTS RT3003 solution, RTK-grade only while it has RTK; its
    ``pos_accuracy`` field says how good it is per record (metres; tens of metres where the
    solution is poor). An estimate is not "wrong" by less than that, so metrics report it
    beside the errors instead of trusting such a reference.

    Parameters
    ----------
    pos_accuracy_m : (N,) the reference's position accuracy per pose (m), NaN where
        unknown (records the logger filled in), or None when the dataset has none.
    poor_m : accuracy above which a pose's reference counts as poor.

    Returns
    -------
    ``truth_pos_accuracy_max_m``, ``truth_pos_accuracy_median_m``, ``truth_poor_pct``
    (percentage of poses above ``poor_m``) and ``n_truth_poor_frames`` (how many); NaN for
    all when unknown.
    """
    keys = ("truth_pos_accuracy_max_m", "truth_pos_accuracy_median_m", "truth_poor_pct",
            "n_truth_poor_frames")
    acc = None if pos_accuracy_m is None else np.asarray(pos_accuracy_m, dtype=float)
    if acc is None or not np.isfinite(acc).any():
        return {k: float("nan") for k in keys}
    a = acc[np.isfinite(acc)]
    poor = a > poor_m
    return dict(zip(keys, (float(a.max()), float(np.median(a)), 100.0 * float(poor.mean()),
                           float(poor.sum()))))
