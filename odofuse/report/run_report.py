"""One run's report: ``report.md``, a self-contained ``report.html`` and ``plots/*.png``.

:func:`render_run_report` is pure (returns ``{relative path: bytes}``);
:func:`write_run_report` writes those files. Both are deterministic: rendering the same
inputs twice gives identical bytes.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from odofuse.core.model_name import ModelName
from odofuse.core.types import Trajectory
from odofuse.report._models import sensors_of, sensors_text
from odofuse.report._render import Table, fmt_num, html_page, png_data_uri
from odofuse.report.notes import causal_start_note, init_gps_note, leakage_note
from odofuse.report.plots import (
    paired_with_ground_truth,
    plot_error_histograms,
    plot_heading_error,
    plot_position_error,
    plot_spread,
    plot_trajectories_top,
)
from odofuse.report.thesis import MODEL_LABELS, SENSOR_LABELS, THESIS_FIGURES

__all__ = [
    "SPREAD_PLOTS",
    "STANDARD_COLUMNS",
    "render_run_report",
    "run_title",
    "sigma_table",
    "rms_table",
    "standard_table",
    "write_files",
    "write_run_report",
]

# Headline metrics shown for every model (keys of odofuse.core.standard_metrics.standard_metrics).
STANDARD_COLUMNS: tuple[str, ...] = (
    "ate_rmse_m",
    "ate_se3_rmse_m",
    "ate_sim3_rmse_m",
    "rpe_trans_rmse_m",
    "rpe_rot_rmse_deg",
    "kitti_t_err_pct",
    "kitti_r_err_deg_per_100m",
    "drift_pct",
    "position_rms_2d_m",
    "init_gps_s",
)

_PLOT_CAPTIONS = {
    "trajectories": "Top view: every sensor model against the ground truth.",
    "position_error": "Position error norm over time (symmetric log scale).",
    "heading_error": "Heading error (twist about the vertical axis) over time.",
    "error_histograms": "Histograms of the position error.",
}


@dataclass(frozen=True)
class SpreadPlot:
    """How a report shows the spread an estimator reports of its own position estimate."""

    name: str  # plots/<name>.png
    caption: str
    ylabel: str
    title: str


_KALMAN = SpreadPlot(
    "position_std",
    "Position standard deviation the Kalman filter reports, the square root of the trace of "
    "its position covariance (the smoothed one for a smoothed model; <model>.causal: the "
    "forward filter's).",
    "sqrt(trace P_position) (m)", "Kalman filter position std")
SPREAD_PLOTS: MappingProxyType[str, SpreadPlot] = MappingProxyType({
    "cascade": SpreadPlot("particle_spread", "Spread of the particle cloud over time.",
                          "particle spread (m)", "Particle cloud spread"),
    "joint": _KALMAN, "ekf": _KALMAN, "ukf": _KALMAN,
})
"""``fusion.estimator`` -> the plot of its spreads; an estimator not here (``gtsam``, a batch
solution that reports none) gets no spread plot."""


def _thesis(v: float | None) -> str:
    """A thesis figure exactly as printed there (``-`` where the thesis has none)."""
    return "-" if v is None else f"{v:g}"


def _sigma(values: Mapping[str, float] | None, quantity: str) -> float | None:
    """A sensor's sigma for ``quantity`` under the keys ``<q>_m``/``<q>_rad`` or ``<q>``."""
    if not values:
        return None
    for key in (f"{quantity}_m", f"{quantity}_rad", quantity):
        if key in values:
            return values[key]
    return None


def sigma_table(sigmas: Mapping[str, Mapping[str, float]] | None) -> Table:
    """Thesis Tables 4 and 5: std of error per sensor (position m, orientation rad)."""
    sig = sigmas or {}
    pos, ori = THESIS_FIGURES["table4_position_std_m"], THESIS_FIGURES["table5_orientation_std_rad"]
    sensors = list(SENSOR_LABELS) + [s for s in sig if s not in SENSOR_LABELS]
    rows = [
        [
            SENSOR_LABELS.get(s, s),
            fmt_num(_sigma(sig.get(s), "position")),
            _thesis(pos.get(s)),
            fmt_num(_sigma(sig.get(s), "orientation")),
            _thesis(ori.get(s)),
        ]
        for s in sensors
    ]
    return Table(
        "Tables 4-5: standard deviation of error per sensor",
        ["sensor", "position std (m)", "thesis T4", "orientation std (rad)", "thesis T5"],
        rows,
        note="Thesis values have no stated unit; read as m and rad.",
    )


def rms_table(metrics: Mapping[str, Mapping[str, float]]) -> Table:
    """Thesis Tables 6 and 7: RMS position and orientation error per sensor model."""
    pos, ori = THESIS_FIGURES["table6_position_rms_m"], THESIS_FIGURES["table7_orientation_rms_rad"]
    rows = []
    n_common = None
    for key, label in MODEL_LABELS.items():
        m = metrics.get(key, {})
        n_common = m.get("n_common_frames", n_common)
        rows.append(
            [
                label,
                fmt_num(m.get("position_rms_m")),
                fmt_num(m.get("position_rms_common_m")),
                _thesis(pos[key]),
                fmt_num(m.get("orientation_rms_rad")),
                _thesis(ori[key]),
                fmt_num(m.get("init_gps_s")),
            ]
        )
    common = ("" if n_common is None else
              f" 'common frames': over the {int(n_common)} frames that every model has a pose "
              "for (GPS alone has none where the receiver had no fix).")
    return Table(
        "Tables 6-7: RMS error per sensor model",
        ["model", "position RMS (m)", "position RMS, common frames (m)", "thesis T6",
         "orientation RMS (rad)", "thesis T7", "GPS used (s)"],
        rows,
        note="'-': model not run here, or not reported by the thesis." + common
        + " 'GPS used': seconds of fixes the model used (init_gps_s): every fix with GPS, the"
        " initial state's (at most imu.align_window_s) without.",
    )


def _model_order(metrics: Mapping[str, Mapping[str, float]]) -> list[str]:
    known = [k for k in MODEL_LABELS if k in metrics]
    return known + [k for k in metrics if k not in MODEL_LABELS]


def standard_table(metrics: Mapping[str, Mapping[str, float]]) -> Table:
    """The standard metrics (ATE, RPE, KITTI segment errors, drift) per model."""
    rows = [
        [m] + [fmt_num(metrics[m].get(c)) for c in STANDARD_COLUMNS] for m in _model_order(metrics)
    ]
    return Table(
        "Standard metrics",
        ["model", *STANDARD_COLUMNS],
        rows,
        note="ATE without alignment, after SE(3) and Sim(3) Umeyama alignment; "
        "RPE over 1 frame; KITTI devkit errors over 100-800 m segments "
        "('-' when the path is shorter than 100 m).",
    )


def _all_metrics_table(metrics: Mapping[str, Mapping[str, float]]) -> Table:
    models = _model_order(metrics)
    keys = sorted({k for m in models for k in metrics[m]})
    rows = [[k] + [fmt_num(metrics[m].get(k)) for m in models] for k in keys]
    return Table("All metrics", ["metric", *models], rows)


def _spreads_to_plot(spreads: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``spreads`` less each ``<model>.causal`` that equals its model's (a filter's output is
    causal itself: the same line twice)."""
    def _repeats_its_output(m: str, s: np.ndarray) -> bool:
        n = ModelName.try_parse(m)
        if n is None or not n.causal or str(n.estimator_output()) not in spreads:
            return False
        return bool(np.array_equal(np.asarray(s), np.asarray(spreads[str(n.estimator_output())]),
                                   equal_nan=True))

    return {m: s for m, s in spreads.items() if not _repeats_its_output(m, s)}


def _plots(
    trajectories: Mapping[str, Trajectory],
    ground_truth: Trajectory | None,
    spreads: Mapping[str, np.ndarray],
    estimator: str | None,
    truth_orientation: bool = True,
) -> tuple[dict[str, bytes], dict[str, str]]:
    """``({name: png}, {name: caption})``; no heading plot against a truth of positions
    only (``truth_orientation`` False)."""
    plots: dict[str, bytes] = {}
    if trajectories or ground_truth is not None:
        plots["trajectories"] = plot_trajectories_top(trajectories, ground_truth)
    if ground_truth is not None and trajectories:
        pairs = paired_with_ground_truth(trajectories, ground_truth)
        if pairs:
            plots["position_error"] = plot_position_error(pairs)
            if truth_orientation:
                plots["heading_error"] = plot_heading_error(pairs)
            plots["error_histograms"] = plot_error_histograms(pairs)
    captions = {name: _PLOT_CAPTIONS[name] for name in plots}
    kind = SPREAD_PLOTS.get(estimator or "")
    if spreads and kind is not None:
        plots[kind.name] = plot_spread(_spreads_to_plot(spreads), trajectories, kind.ylabel,
                                       kind.title)
        captions[kind.name] = kind.caption
    return plots, captions


def render_run_report(
    trajectories: Mapping[str, Trajectory],
    ground_truth: Trajectory | None,
    metrics: Mapping[str, Mapping[str, float]],
    spreads: Mapping[str, np.ndarray],
    sigmas: Mapping[str, Mapping[str, float]] | None,
    title: str,
    thesis_tables: bool = True,
    note: str | None = None,
    plots: bool = True,
    estimator: str | None = None,
    truth_orientation: bool = True,
) -> dict[str, bytes]:
    """Render the run report: ``{"report.md", "report.html", "plots/<name>.png": bytes}``.

    Parameters
    ----------
    trajectories : model key (``imu``, ``vision``, ``vision_imu``, ``gps``,
        ``vision_imu_gps``, or any other) -> estimated trajectory.
    ground_truth : reference trajectory in the same world, or None (no error plots).
    metrics : model key -> :func:`odofuse.core.standard_metrics.standard_metrics` dict.
    spreads : model key -> (N,) or (N, k) spread the estimator reports of its position
        (m): a particle cloud's, or a Kalman filter's covariance; may be empty.
    sigmas : sensor (``vision``, ``imu``, ``gps``) -> ``{"position_m": .., "orientation_rad":
        ..}`` standard deviations fed to the filter, or None.
    title : page title. thesis_tables : include Tables 4-7 beside the thesis's figures.
    note : a paragraph under the title (e.g. "no ground truth: ..."), or None.
    plots : draw the plots (False: tables only).
    estimator : ``fusion.estimator`` of the run: which spread plot ``spreads`` get
        (:data:`SPREAD_PLOTS`); None or an estimator not there: none.
    truth_orientation : False where ``ground_truth`` holds positions only (no heading plot).
    """
    plots, captions = _plots(trajectories, ground_truth, spreads, estimator,
                             truth_orientation) if plots else ({}, {})
    tables = [sigma_table(sigmas), rms_table(metrics)] if thesis_tables else []
    tables += [standard_table(metrics)] if metrics else []

    md = [f"# {title}", ""]
    body = []
    if note:
        md += [f"**{note}**", ""]
        body.append(f'<p class="note"><strong>{html.escape(note)}</strong></p>')
    for t in tables:
        md += [t.to_markdown(), ""]
        body.append(t.to_html())
    md.append("## Plots\n")
    body.append("<h2>Plots</h2>")
    for name, png in plots.items():
        cap = captions[name]
        md += [f"![{cap}](plots/{name}.png)", ""]
        body.append(
            f'<figure><img alt="{html.escape(name)}" src="{png_data_uri(png)}">'
            f"<figcaption>{html.escape(cap)}</figcaption></figure>"
        )
    if metrics:
        everything = _all_metrics_table(metrics)
        md += ["", everything.to_markdown()]
        body.append(everything.to_html())
    files = {f"plots/{name}.png": png for name, png in plots.items()}
    files["report.md"] = "\n".join(md).encode()
    files["report.html"] = html_page(title, "\n".join(body)).encode()
    return files


def write_files(out_dir: Path, files: Mapping[str, bytes]) -> dict[str, Path]:
    """Write ``{relative path: bytes}`` under ``out_dir``; returns ``{relative path: Path}``."""
    out = {}
    for rel, data in files.items():
        path = Path(out_dir) / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        out[rel] = path
    return out


def write_run_report(
    out_dir: Path,
    trajectories: Mapping[str, Trajectory],
    ground_truth: Trajectory | None,
    metrics: Mapping[str, Mapping[str, float]],
    spreads: Mapping[str, np.ndarray],
    sigmas: Mapping[str, Mapping[str, float]] | None,
    title: str,
    thesis_tables: bool = True,
    estimator: str | None = None,
) -> dict[str, Path]:
    """Write :func:`render_run_report`'s files under ``out_dir``.

    Returns
    -------
    ``{"report.md": Path, "report.html": Path, "plots/trajectories.png": Path, ...}``.
    """
    files = render_run_report(
        trajectories, ground_truth, metrics, spreads, sigmas, title, thesis_tables,
        estimator=estimator,
    )
    return write_files(out_dir, files)


def run_title(dataset_name: str, sensors: Iterable[str], estimator: str | None,
              experiment: str) -> str:
    """``odofuse: kitti_raw/2011_09_26_drive_0005, sensors imu + gps, fusion joint,
    experiment default``: the sensors that ran (and the estimator where any are fused)."""
    used = sensors_of(sensors)
    fused = f", fusion {estimator}" if estimator and len(used) > 1 else ""
    return f"odofuse: {dataset_name}, sensors {sensors_text(used)}{fused}, experiment {experiment}"


def render_report(dataset_name: str, metrics: Mapping[str, Any], sigmas: Mapping[str, Any],
                  cfg: Mapping[str, Any]) -> dict[str, bytes]:
    """The report files of a run from its ``metrics`` artefact (deterministic bytes).

    Parameters
    ----------
    dataset_name : e.g. ``"kitti_raw/2011_09_30_drive_0020"``.
    metrics : the metrics step's artefact (trajectories, ground truth, models, spreads).
    sigmas : sensor -> :class:`odofuse.core.sigma.SensorSigma` fed to the filters.
    cfg : ``report``, ``sensors``, ``experiment`` and ``fusion.estimator`` settings
        (``report.plots=false`` leaves the plots out, ``report.html=false`` the HTML page;
        the title names ``sensors.use``, the sensors that ran).
    """
    table = {s: {"position_m": v.position_m, "orientation_rad": v.orientation_rad}
             for s, v in sigmas.items()}
    estimator = cfg.get("fusion.estimator")
    title = run_title(dataset_name, cfg["sensors"]["use"], estimator, cfg["experiment"]["name"])
    info = metrics.get("info", {})
    # the evaluation note: no ground truth, or truth the dataset has but that is not scored
    oriented = bool(info.get("truth_has_orientation", True))
    note = info.get("evaluation", "no ground truth") if (
        metrics["ground_truth"] is None or info.get("truth_left_out_frames", 0)
        or not oriented) else None
    for extra in (init_gps_note(info.get("imu_init"), metrics["models"]),
                  causal_start_note(info.get("imu_init"), metrics["models"]),
                  leakage_note(metrics.get("calibration"))):
        if extra:
            note = f"{note}; {extra}" if note else extra
    rep = cfg.get("report", {})
    files = render_run_report(metrics["trajectories"], metrics["ground_truth"],
                              metrics["models"], metrics["spreads"], table, title,
                              thesis_tables=True, note=note,
                              plots=bool(rep.get("plots", True)), estimator=estimator,
                              truth_orientation=oriented)
    if not rep.get("html", True):
        files.pop("report.html", None)
    return files
