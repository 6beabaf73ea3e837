"""Metrics of an estimated trajectory file against a reference file (``mode=evaluate``,
``odofuse-eval``): the figures, their table, and the ``metrics.json`` that holds them."""

from __future__ import annotations

import json
import math
import os
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

from odofuse.core.metrics import AlignMode, associate_by_time, ate
from odofuse.core.standard_metrics import POSITION_KEYS, standard_metrics
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io.trajectory_files import (
    detect_trajectory_format,
    positions_only,
    read_kitti_trajectory,
    read_tum,
)
from odofuse.report._render import Table

__all__ = ["evaluate_files", "evaluate_to_folder", "evaluation_table", "resolve_format"]

FileFormat = Literal["auto", "kitti", "tum"]
_NAMES = {"kitti": "KITTI pose file (12 values a line)",
          "tum": "TUM file (8 values a line: t x y z qx qy qz qw)"}
_ALIGN_LABEL = {"none": "no alignment", "origin": "first poses aligned",
                "se3": "SE(3) Umeyama alignment", "sim3": "Sim(3) Umeyama alignment"}


def resolve_format(path: Path, fmt: str, option: str = "eval.format") -> str:
    """``"kitti"`` or ``"tum"``: the format of ``path``, detected when ``fmt`` is ``"auto"``.

    Raises
    ------
    ConfigError : ``fmt`` is not auto, kitti or tum (``option`` names the setting).
    DataFormatError : the file is in the other format than ``fmt`` says (the message says
        which value of ``option`` to set), or in neither.
    """
    if fmt not in ("auto", "kitti", "tum"):
        raise ConfigError(f"{option}: {fmt!r} is not one of auto, kitti, tum")
    found, line = detect_trajectory_format(Path(path))
    if fmt != "auto" and found != fmt:
        raise DataFormatError(
            f"a {_NAMES[found]}, not a {_NAMES[fmt]}: set {option}={found}, or {option}=auto "
            "to detect it", Path(path), line)
    return found


def evaluate_files(
    estimate: Path,
    reference: Path,
    fmt: FileFormat | str = "auto",
    align: AlignMode | str = "se3",
    max_diff_s: float = 0.01,
    option: str = "eval.format",
) -> dict[str, float]:
    """Every standard metric of ``estimate`` against ``reference``.

    KITTI files are associated by index (same number of poses required; world
    ``cam0_first``, y down); TUM files by timestamp within ``max_diff_s`` (world z up).
    ``fmt`` ``"auto"`` detects the format of each file (both must be in the same one).
    ``align`` picks the alignment of the extra ``ate_<align>_*`` keys (``none``, ``origin``,
    ``se3``, ``sim3``); :func:`~odofuse.core.standard_metrics.standard_metrics` keys are
    always there.
    ``option`` names the format setting in error messages. A reference of positions only
    (a run's NavSatFix truth, :func:`~odofuse.io.trajectory_files.positions_only`) gives the
    :data:`~odofuse.core.standard_metrics.POSITION_KEYS` alone.
    """
    if align not in ("none", "origin", "se3", "sim3"):
        raise ConfigError(f"eval.align: {align!r} is not one of none, origin, se3, sim3")
    fmt_est = resolve_format(Path(estimate), str(fmt), option)
    fmt_ref = resolve_format(Path(reference), str(fmt), option)
    if fmt_est != fmt_ref:
        raise DataFormatError(
            f"the estimate {estimate} is a {_NAMES[fmt_est]} but the reference is a "
            f"{_NAMES[fmt_ref]}: give both in one format (a KITTI file has no timestamps)",
            Path(reference))
    if fmt_est == "kitti":
        est, ref = read_kitti_trajectory(Path(estimate)), read_kitti_trajectory(Path(reference))
        if len(est) != len(ref):
            raise DataFormatError(
                f"{len(est)} poses but the reference {reference} has {len(ref)}"
                " (KITTI files are associated by index)",
                Path(estimate),
            )
    else:
        est, ref = associate_by_time(
            read_tum(Path(estimate)), read_tum(Path(reference)), max_diff_s=max_diff_s
        )
    oriented = not positions_only(Path(reference))
    out = standard_metrics(est, ref)
    out.update(ate(est, ref, align))
    return out if oriented else {k: v for k, v in out.items() if k in POSITION_KEYS}


def _cell(v: float | None, count: bool = False) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{int(v)}" if count else f"{v:.6f}"


def evaluation_table(figures: Mapping[str, float], align: str) -> Table:
    """One table of the headline figures: ATE after ``align``, RPE, KITTI devkit errors."""
    a = f"ate_{align}"
    rows = [
        (f"{a}_rmse_m", f"ATE RMSE, {_ALIGN_LABEL[align]}"),
        (f"{a}_mean_m", "ATE mean"), (f"{a}_median_m", "ATE median"),
        (f"{a}_max_m", "ATE max"), (f"{a}_rot_rmse_deg", "rotation error RMSE (ATE poses)"),
        *([(f"{a}_scale", "Sim(3) scale")] if align == "sim3" else []),
        ("rpe_trans_rmse_m", "RPE translation RMSE, 1 frame"),
        ("rpe_rot_rmse_deg", "RPE rotation RMSE, 1 frame"),
        ("kitti_t_err_pct", "KITTI devkit translation error, 100-800 m segments"),
        ("kitti_r_err_deg_per_100m", "KITTI devkit rotation error, 100-800 m segments"),
        ("drift_pct", "end-point drift / path length"),
        ("path_length_m", "reference path length"),
        ("n_poses", "poses paired"),
    ]
    return Table("Evaluation", ["figure", "metrics.json key", "value"],
                 [[what, k, _cell(figures.get(k), k == "n_poses")] for k, what in rows],
                 note="'-': not defined here (KITTI devkit errors need a path of 100 m or "
                      "more); every figure is in metrics.json")


def evaluate_to_folder(
    estimate: Path,
    reference: Path,
    out_dir: Path,
    fmt: FileFormat | str = "auto",
    align: AlignMode | str = "se3",
    max_diff_s: float = 0.01,
    option: str = "eval.format",
) -> tuple[dict[str, float], Path]:
    """:func:`evaluate_files`, written to ``out_dir/metrics.json`` (whole or not at all).

    The file holds ``models.estimate`` (every figure; None where undefined), the two paths,
    the detected ``format``, ``align`` and ``t_max_diff_s``. Returns the figures and the path.
    """
    figures = evaluate_files(Path(estimate), Path(reference), fmt, align, max_diff_s, option)
    doc = {"models": {"estimate": {k: (v if math.isfinite(v) else None)
                                   for k, v in figures.items()}},
           "estimate": str(estimate), "reference": str(reference),
           "format": resolve_format(Path(estimate), str(fmt), option), "align": str(align),
           "t_max_diff_s": float(max_diff_s)}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / f".metrics-{uuid.uuid4().hex[:8]}.json"
    try:
        tmp.write_text(json.dumps(doc, indent=1, sort_keys=True))
        os.replace(tmp, out_dir / "metrics.json")
    finally:
        tmp.unlink(missing_ok=True)
    return figures, out_dir / "metrics.json"
