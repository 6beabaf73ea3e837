"""Sweep summary: ``summary.csv``, ``summary.md``, ``summary.html`` and a chart.

The table has one row per job (wide form) or one row per (job, model) with a ``model``
column (long form, as ``odofuse.pipeline.callbacks.sweep_table`` builds it); the other
text columns are the job's overrides, the numeric ones its metrics; a failed job has one
row with ``status`` ``failed`` and its reason in ``error`` (:mod:`odofuse.report._jobs`).

Each job is ranked by its fullest fused model (``imu_gps`` in an IMU+GPS sweep); the title
names the sensors that ran. A sweep over drives (``odofuse-drives``) gets the per-drive
view instead of the ablation chart: the drives ranked by the fused model and the fraction
of drives under each error (:mod:`odofuse.report.drive_report`).
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pandas as pd

from odofuse.errors import OdofuseError
from odofuse.report._jobs import (
    DRIVE_KEYS,
    FULLEST_FIRST,
    drive_key,
    job_key,
    job_label,
    ranking_models,
    sensors_of,
    sensors_text,
    split_failed,
    split_overrides,
)
from odofuse.report._render import (
    Table,
    figure_png,
    fmt_num,
    html_page,
    new_figure,
    png_data_uri,
)
from odofuse.report.drive_report import drive_table, render_drive_page, write_drive_summary
from odofuse.report.run_report import STANDARD_COLUMNS, write_files

__all__ = ["DRIVE_KEYS", "FULLEST_FIRST", "drive_table", "failed_lines", "rank_jobs",
           "render_sweep_report", "split_overrides", "sweep_title", "write_drive_summary",
           "write_sweep_report"]

_HEADLINE = (*STANDARD_COLUMNS, "position_rms_m", "orientation_rms_rad")
_label = job_label  # the chart's and the tests' name for it
FRACTION_PNG = "fraction_under_error.png"
"""A drive sweep's figure (in place of ``ablation.png``)."""


def _default_metric(table: pd.DataFrame) -> str:
    numeric = [c for c in table.columns if pd.api.types.is_numeric_dtype(table[c])]
    for cand in ("ate_rmse_m", "ate_se3_rmse_m"):
        if cand in numeric:
            return cand
    ends = [c for c in numeric if str(c).endswith("ate_rmse_m")]
    if ends:
        return ends[0]
    if not numeric:
        raise OdofuseError("write_sweep_report: the table has no numeric metric column")
    return numeric[0]


def rank_jobs(
    table: pd.DataFrame, rank_by: str | None = None, model: str | None = None
) -> tuple[pd.DataFrame, str, str | None]:
    """Sort ``table`` by ``rank_by`` (lower is better, NaN last) of each job's ranking model:
    ``model``, or the job's fullest fused model (:func:`odofuse.report._jobs.fullest_model`).

    Returns
    -------
    ``(sorted table, metric used, model used or None for wide tables)``; where the jobs'
    sensor sets differ, the models used, joined by ``", "``.
    """
    metric = rank_by or _default_metric(table)
    if metric not in table.columns:
        raise OdofuseError(f"write_sweep_report: no column {metric!r} to rank by")
    jobs = job_key(table)
    if "model" not in table.columns:
        return table.sort_values(metric, na_position="last", kind="stable"), metric, None
    chosen = ranking_models(table, model)
    mine = [chosen.get(j) == str(m) for j, m in zip(jobs, table["model"])]
    score = table[mine].groupby(jobs[mine])[metric].min()
    order = {j: k for k, j in enumerate(score.sort_values(na_position="last").index)}
    key = jobs.map(lambda j: order.get(j, len(order)))
    sorted_t = table.assign(_k=key.values).sort_values(["_k"], kind="stable").drop(columns="_k")
    used = list(dict.fromkeys(chosen.values())) or [model or "-"]
    return sorted_t, metric, ", ".join(used)


def sweep_title(table: pd.DataFrame) -> str:
    """``odofuse sweep: 3 jobs on kitti_raw, sensors imu + gps`` (``odofuse drives: 53 ...
    drives`` for a sweep over drives): the sensors are those of the models each job ran."""
    _, constant = split_overrides(table)
    ok, _ = split_failed(table)
    n = len(set(job_key(table)))
    if "model" in ok.columns:
        jobs = job_key(ok)
        sets = list(dict.fromkeys(tuple(sensors_of(ok.loc[jobs == j, "model"].dropna()))
                                  for j in dict.fromkeys(jobs)))
        sensors = " / ".join(sensors_text(s) for s in sets if s)
    else:
        sensors = constant.get("sensors", "")
    where = constant.get("dataset", "")
    key = drive_key(table)
    if key is not None:
        what = "sequences" if key == "dataset.sequence" else "drives"
        n_drives = table[key].nunique()
        head = (f"odofuse drives: {n_drives} {where + ' ' if where else ''}{what}"
                + (f", {n} jobs" if n != n_drives else ""))
    else:
        head = f"odofuse sweep: {n} jobs" + (f" on {where}" if where else "")
    return head + (f", sensors {sensors}" if sensors else "")


def failed_lines(table: pd.DataFrame) -> list[str]:
    """One line per failed job: ``job 2 (swept overrides): reason``."""
    _, failed = split_failed(table)
    if failed.empty:
        return []
    labels = job_label(table)
    return [f"job {labels[i]}: "
            f"{failed.at[i, 'error'] if 'error' in failed.columns else 'failed'}"
            for i in failed.index]


def _bar_chart(table: pd.DataFrame, metric: str, model: str | None) -> bytes:
    labels = job_label(table)
    jobs = job_key(table)
    ranked = set((model or "").split(", "))
    if "model" in table.columns:
        models = list(dict.fromkeys(table["model"].astype(str)))
        job_order = list(dict.fromkeys(jobs))
        lab = dict(zip(jobs, labels))
        values = {
            m: [
                table[(jobs == j) & (table["model"].astype(str) == m)][metric].min()
                for j in job_order
            ]
            for m in models
        }
        names = [lab[j] for j in job_order]
    else:
        models, names = [metric], list(labels)
        values = {metric: list(table[metric])}
    n_jobs, n_models = len(names), len(models)
    with new_figure(10, max(3.0, 0.35 * n_jobs * max(1, n_models) ** 0.5 + 1.5)) as fig:
        ax = fig.add_subplot()
        height = 0.8 / n_models
        y = np.arange(n_jobs)
        for k, m in enumerate(models):
            v = np.array([np.nan if x is None else float(x) for x in values[m]])
            ax.barh(
                y + k * height - 0.4 + height / 2,
                np.nan_to_num(v),
                height=height,
                color=f"C{k % 10}",
                label=m,
                edgecolor="black" if m in ranked else None,
            )
        flat = np.array(
            [
                float(x)
                for m in models
                for x in values[m]
                if x is not None and np.isfinite(float(x)) and float(x) > 0
            ]
        )
        if len(flat) and flat.max() / flat.min() > 20:
            ax.set_xscale("log")
        ax.set_yticks(y, names, fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel(metric)
        ax.grid(True, axis="x", alpha=0.3)
        if n_models > 1:
            ax.legend(fontsize=8, loc="best")
        by = f" of {model}" if model else ""
        ax.set_title(f"Ablation ranked by {metric}{by} (best at top)")
        return figure_png(fig)


def _summary_table(table: pd.DataFrame, metric: str) -> Table:
    swept, _ = split_overrides(table)
    text = [c for c in ("job",) if c in table.columns] + swept + (
        ["model"] if "model" in table.columns else [])
    nums = [c for c in _HEADLINE if c in table.columns]
    if metric not in nums:
        nums.insert(0, metric)
    cols = text + nums
    rows = [
        [
            fmt_num(table.at[i, c])
            if not isinstance(table.at[i, c], float) or not math.isnan(table.at[i, c])
            else "-"
            for c in cols
        ]
        for i in table.index
    ]
    return Table("", [str(c) for c in cols], rows)


def _ranked_by(metric: str, chosen: str | None) -> str:
    if not chosen:
        return f"`{metric}`"
    if ", " in chosen:
        return f"`{metric}` of each job's fullest fused model (`{chosen}`)"
    return f"`{metric}` of model `{chosen}`" + (" (fused)" if "_" in chosen else "")


def _failed_block(lines: list[str]) -> tuple[str, str]:
    """``(markdown, html)`` of the failed-jobs list (empty strings without one)."""
    if not lines:
        return "", ""
    md = "## Failed jobs\n\n" + "".join(f"- {ln}\n" for ln in lines) + "\n"
    items = "".join(f"<li>{html.escape(ln)}</li>" for ln in lines)
    return md, f'<h2>Failed jobs</h2>\n<ul class="failed">{items}</ul>\n'


def render_sweep_report(
    table: pd.DataFrame, title: str | None = None, rank_by: str | None = None,
    model: str | None = None
) -> dict[str, bytes]:
    """``{"summary.csv", "summary.md", "summary.html", chart: bytes}`` (pure); the chart is
    ``ablation.png``, or :data:`FRACTION_PNG` for a sweep over drives. ``title`` None: from
    the sensors that ran (:func:`sweep_title`)."""
    if table.empty:
        raise OdofuseError("write_sweep_report: empty table")
    # a metric that is null in every job (None in metrics.json) is numeric, not an override
    empty = [c for c in table.columns if table[c].isna().all() and c not in ("error",)]
    table = table.astype({c: float for c in empty})
    title = title or sweep_title(table)
    ok, _ = split_failed(table)
    failed_md, failed_html = _failed_block(failed_lines(table))
    n_failed = len(failed_lines(table))
    swept, constant = split_overrides(table)
    same = ", ".join(f"`{k}={v}`" for k, v in constant.items())
    same_md = f"Same in every job: {same}\n\n" if constant else ""
    same_html = (f'<p class="constants" style="font-size:small">Same in every job: '
                 f"{html.escape(same).replace('`', '')}</p>\n" if constant else "")
    files = {"summary.csv": table.to_csv(index=False).encode()}
    if ok.empty:
        md = f"# {title}\n\nEvery job failed.\n\n{same_md}{failed_md}"
        body = f"<p>Every job failed.</p>\n{same_html}{failed_html}"
        return {**files, "summary.md": md.encode(),
                "summary.html": html_page(title, body).encode()}
    ranked, metric, chosen = rank_jobs(ok, rank_by, model)
    summary = _summary_table(ranked, metric)
    drives = render_drive_page(table, rank_by, model) if "model" in table.columns else None
    if drives is not None:
        md = (f"# {title}\n\n{drives.markdown(FRACTION_PNG, same_md)}\n{failed_md}"
              f"## Every job and model\n\nRanked by {_ranked_by(metric, chosen)}.\n\n"
              f"{summary.to_markdown()}\n")
        body = (f"{drives.html(same_html)}\n{failed_html}<details><summary>Every job and "
                f"model, ranked by {html.escape(_ranked_by(metric, chosen)).replace('`', '')}"
                f" (every column is in summary.csv)</summary>\n{summary.to_html()}\n"
                "</details>")
        return {**files, "summary.md": md.encode(),
                "summary.html": html_page(title, body).encode(), FRACTION_PNG: drives.png}
    png = _bar_chart(ranked, metric, chosen)
    intro = (
        f"{len(set(job_key(table)))} jobs, ranked by {_ranked_by(metric, chosen)} "
        "(lower is better). "
        + (f"{n_failed} failed (listed below the table). " if n_failed else "")
        + (f"Swept: {', '.join(f'`{c}`' for c in swept)}. " if swept else "")
        + "Headline metrics only; every column is in summary.csv."
    )
    md = (f"# {title}\n\n{intro}\n\n{same_md}{summary.to_markdown()}\n{failed_md}"
          "![ablation](ablation.png)\n")
    body = (
        f"<p>{html.escape(intro).replace('`', '')}</p>\n{same_html}{summary.to_html()}\n"
        f'{failed_html}<figure><img alt="ablation" src="{png_data_uri(png)}"></figure>'
    )
    return {**files, "summary.md": md.encode(), "summary.html": html_page(title, body).encode(),
            "ablation.png": png}


def write_sweep_report(
    out_dir: Path,
    table: pd.DataFrame,
    title: str | None = None,
    rank_by: str | None = None,
    model: str | None = None,
) -> dict[str, Path]:
    """Write the sweep summary into ``out_dir``.

    Parameters
    ----------
    table : rows = jobs (or (job, model) pairs with a ``model`` column); columns = their
        overrides (text) and metrics (numbers, units in the names).
    title : the page's title (default: :func:`sweep_title`, from the sensors that ran).
    rank_by : metric column to rank by (default ``ate_rmse_m``; a drive sweep's per-drive
        view: ``position_rms_2d_m``, as ``drives.md``).
    model : in a long table, the model whose metric ranks the jobs (default: each job's
        fullest fused model).

    Returns
    -------
    ``{"summary.csv": Path, "summary.md": Path, "summary.html": Path, "ablation.png": Path}``
    (:data:`FRACTION_PNG` instead of ``ablation.png`` for a sweep over drives).
    """
    return write_files(out_dir, render_sweep_report(table, title, rank_by, model))
