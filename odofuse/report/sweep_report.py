"""Sweep summary: ``summary.csv``, ``summary.md``, ``summary.html`` and ``ablation.png``.

The table has one row per job (wide form) or one row per (job, model) with a ``model``
column (long form, as ``odofuse.pipeline.callbacks.sweep_table`` builds it); the other
text columns are the job's overrides, the numeric ones its metrics.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pandas as pd

from odofuse.errors import OdofuseError
from odofuse.report._render import (
    Table,
    figure_png,
    fmt_num,
    html_page,
    new_figure,
    png_data_uri,
)
from odofuse.report.run_report import STANDARD_COLUMNS, write_files

__all__ = ["FULLEST_FIRST", "rank_jobs", "render_sweep_report", "write_sweep_report"]

# Which model ranks a sweep when none is named: the fullest fused model present.
FULLEST_FIRST: tuple[str, ...] = ("vision_imu_gps", "vision_imu", "gps", "vision", "imu")
_HEADLINE = (*STANDARD_COLUMNS, "position_rms_m", "orientation_rms_rad")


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


def _job_key(table: pd.DataFrame) -> pd.Series:
    if "job" in table.columns:
        return table["job"].astype(str)
    return pd.Series([str(i) for i in table.index], index=table.index)


def _label(table: pd.DataFrame) -> pd.Series:
    """``job (k=v, ...)`` from the job name and its override columns."""
    text = [
        c
        for c in table.columns
        if c not in ("job", "model") and not pd.api.types.is_numeric_dtype(table[c])
    ]
    jobs = _job_key(table)
    out = []
    for idx in table.index:
        parts = [f"{c}={table.at[idx, c]}" for c in text if pd.notna(table.at[idx, c])]
        lab = jobs[idx] + (f" ({', '.join(parts)})" if parts else "")
        out.append(lab if len(lab) <= 70 else lab[:67] + "...")
    return pd.Series(out, index=table.index)


def rank_jobs(
    table: pd.DataFrame, rank_by: str | None = None, model: str | None = None
) -> tuple[pd.DataFrame, str, str | None]:
    """Sort ``table`` by ``rank_by`` (lower is better, NaN last) of ``model``'s row per job.

    Returns
    -------
    ``(sorted table, metric used, model used or None for wide tables)``.
    """
    metric = rank_by or _default_metric(table)
    if metric not in table.columns:
        raise OdofuseError(f"write_sweep_report: no column {metric!r} to rank by")
    jobs = _job_key(table)
    if "model" in table.columns:
        present = list(dict.fromkeys(table["model"].astype(str)))
        chosen = model or next((m for m in FULLEST_FIRST if m in present), present[0])
        score = table[table["model"].astype(str) == chosen].groupby(jobs)[metric].min()
        order = {j: k for k, j in enumerate(score.sort_values(na_position="last").index)}
        key = jobs.map(lambda j: order.get(j, len(order)))
        sorted_t = table.assign(_k=key.values).sort_values(["_k"], kind="stable").drop(columns="_k")
        return sorted_t, metric, chosen
    return table.sort_values(metric, na_position="last", kind="stable"), metric, None


def _bar_chart(table: pd.DataFrame, metric: str, model: str | None) -> bytes:
    labels = _label(table)
    jobs = _job_key(table)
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
                edgecolor="black" if m == model else None,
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
        ranked = f" of {model}" if model else ""
        ax.set_title(f"Ablation ranked by {metric}{ranked} (best at top)")
        return figure_png(fig)


def _summary_table(table: pd.DataFrame, metric: str) -> Table:
    text = [c for c in table.columns if not pd.api.types.is_numeric_dtype(table[c])]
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


def render_sweep_report(
    table: pd.DataFrame, title: str, rank_by: str | None = None, model: str | None = None
) -> dict[str, bytes]:
    """``{"summary.csv", "summary.md", "summary.html", "ablation.png": bytes}`` (pure)."""
    if table.empty:
        raise OdofuseError("write_sweep_report: empty table")
    # a metric that is null in every job (None in metrics.json) is numeric, not an override
    empty = [c for c in table.columns if table[c].isna().all()]
    table = table.astype({c: float for c in empty})
    ranked, metric, chosen = rank_jobs(table, rank_by, model)
    png = _bar_chart(ranked, metric, chosen)
    summary = _summary_table(ranked, metric)
    what = f"`{metric}`" + (f" of model `{chosen}`" if chosen else "")
    intro = (
        f"{len(set(_job_key(table)))} jobs, ranked by {what} (lower is better). "
        "Headline metrics only; every column is in summary.csv."
    )
    md = f"# {title}\n\n{intro}\n\n{summary.to_markdown()}\n![ablation](ablation.png)\n"
    body = (
        f"<p>{html.escape(intro).replace('`', '')}</p>\n{summary.to_html()}\n"
        f'<figure><img alt="ablation" src="{png_data_uri(png)}"></figure>'
    )
    return {
        "summary.csv": table.to_csv(index=False).encode(),
        "summary.md": md.encode(),
        "summary.html": html_page(title, body).encode(),
        "ablation.png": png,
    }


def write_sweep_report(
    out_dir: Path,
    table: pd.DataFrame,
    title: str,
    rank_by: str | None = None,
    model: str | None = None,
) -> dict[str, Path]:
    """Write the sweep summary into ``out_dir``.

    Parameters
    ----------
    table : rows = jobs (or (job, model) pairs with a ``model`` column); columns = their
        overrides (text) and metrics (numbers, units in the names).
    rank_by : metric column to rank by (default ``ate_rmse_m``).
    model : in a long table, the model whose metric ranks the jobs (default: the fullest
        fused model present, :data:`FULLEST_FIRST`).

    Returns
    -------
    ``{"summary.csv": Path, "summary.md": Path, "summary.html": Path, "ablation.png": Path}``.
    """
    return write_files(out_dir, render_sweep_report(table, title, rank_by, model))
