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

__all__ = ["DRIVE_KEYS", "FULLEST_FIRST", "drive_table", "rank_jobs", "render_sweep_report",
           "split_overrides", "write_drive_summary", "write_sweep_report"]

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


def _override_columns(table: pd.DataFrame) -> list[str]:
    """The text columns other than ``job`` and ``model``: the jobs' overrides."""
    return [
        c
        for c in table.columns
        if c not in ("job", "model") and not pd.api.types.is_numeric_dtype(table[c])
    ]


def split_overrides(table: pd.DataFrame) -> tuple[list[str], dict[str, str]]:
    """``(swept, constant)``: override columns whose value differs between jobs, and the
    others with their one value (``{key: value}``, in column order)."""
    swept, constant = [], {}
    for c in _override_columns(table):
        values = table[c].astype(object).where(table[c].notna(), None)
        distinct = set(values.map(lambda v: None if v is None else str(v)))
        if len(distinct) > 1:
            swept.append(c)
        else:
            (only,) = distinct
            constant[str(c)] = "" if only is None else only
    return swept, constant


def _label(table: pd.DataFrame) -> pd.Series:
    """``job (k=v, ...)`` from the job name and the overrides that vary between jobs."""
    text, _ = split_overrides(table)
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
    swept, constant = split_overrides(table)
    intro = (
        f"{len(set(_job_key(table)))} jobs, ranked by {what} (lower is better). "
        + (f"Swept: {', '.join(f'`{c}`' for c in swept)}. " if swept else "")
        + "Headline metrics only; every column is in summary.csv."
    )
    same = ", ".join(f"`{k}={v}`" for k, v in constant.items())
    same_md = f"Same in every job: {same}\n\n" if constant else ""
    md = (f"# {title}\n\n{intro}\n\n{same_md}{summary.to_markdown()}\n"
          "![ablation](ablation.png)\n")
    same_html = (f'<p class="constants" style="font-size:small">Same in every job: '
                 f"{html.escape(same).replace('`', '')}</p>\n" if constant else "")
    body = (
        f"<p>{html.escape(intro).replace('`', '')}</p>\n{same_html}{summary.to_html()}\n"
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


# ------------------------------------------------------------------------- per drive
DRIVE_KEYS = ("dataset.drive", "dataset.sequence")
"""Override columns that name a drive: a sweep over one of them gets a per-drive summary."""


def drive_table(table: pd.DataFrame, metric: str = "position_rms_2d_m",
                reference: str = "gps") -> pd.DataFrame | None:
    """One row per drive, a column per model, then the aggregate rows.

    Parameters
    ----------
    table : the long sweep table (``job``, override columns, ``model``, metrics), with a
        :data:`DRIVE_KEYS` column that varies between jobs.
    metric : the figure compared (default: 2-D position RMSE without alignment, m).
    reference : the single-sensor model the fused ones are compared with.

    Returns
    -------
    DataFrame indexed by drive with ``<model>`` (metric) and, when ``reference`` is present,
    ``<model>/<reference>`` (ratio) columns; the last three rows are ``median``, ``worst``
    (largest) and ``worse than <reference>`` (how many drives exceed ``reference``'s figure,
    for the models and ratios). When other overrides are swept too (``-m fusion=joint,ekf``)
    there is one such block per setting, named in a first column ``setting``. None when no
    drive column varies or ``metric`` is absent.
    """
    swept, _ = split_overrides(table)
    key = next((k for k in DRIVE_KEYS if k in swept), None)
    if key is None or "model" not in table.columns or metric not in table.columns:
        return None
    others = [c for c in swept if c != key]
    if not others:
        return _drive_block(table, key, metric, reference)
    blocks = []
    labels = table[others].astype(str).agg(", ".join, axis=1) if len(others) > 1 else \
        table[others[0]].astype(str)
    names = [f"{c}=" for c in others]
    for label in dict.fromkeys(labels):
        block = _drive_block(table[labels == label], key, metric, reference)
        parts = str(label).split(", ") if len(others) > 1 else [str(label)]
        block.insert(0, "setting", ", ".join(n + v for n, v in zip(names, parts)))
        blocks.append(block)
    out = pd.concat(blocks)
    out.index.name = key
    return out


def _drive_block(table: pd.DataFrame, key: str, metric: str, reference: str) -> pd.DataFrame:
    """:func:`drive_table` of jobs that differ by drive only."""
    wide = table.pivot_table(index=key, columns="model", values=metric, aggfunc="first")
    wide = wide[[m for m in dict.fromkeys(table["model"].astype(str)) if m in wide.columns]]
    wide.index = wide.index.astype(str)
    wide.columns = [str(c) for c in wide.columns]
    fused = [m for m in wide.columns if m != reference and reference in m.split("_")]
    for m in fused if reference in wide.columns else []:
        wide[f"{m}/{reference}"] = wide[m] / wide[reference]
    agg = {"median": wide.median(), "worst": wide.max()}
    if reference in wide.columns:
        worse = {c: float((wide[c] > wide[reference]).sum()) for c in wide.columns
                 if c != reference and not c.endswith(f"/{reference}")}
        worse.update({c: float((wide[c] > 1.0).sum()) for c in wide.columns
                      if c.endswith(f"/{reference}")})
        agg[f"worse than {reference}"] = pd.Series(worse)
    rows = pd.DataFrame(agg).T.reindex(columns=wide.columns)
    out = pd.concat([wide, rows])
    out.index.name = key
    return out


def write_drive_summary(out_dir: Path, table: pd.DataFrame,
                        metric: str = "position_rms_2d_m") -> dict[str, Path]:
    """``drives.csv`` and ``drives.md`` of a sweep over drives (nothing otherwise)."""
    drives = drive_table(table, metric)
    if drives is None:
        return {}
    n = len({i for i in drives.index if i not in ("median", "worst")
             and not str(i).startswith("worse than")})
    cols = [str(drives.index.name), *map(str, drives.columns)]
    rows = [[str(i), *(fmt_num(v) if isinstance(v, (int, float, np.floating)) and pd.notna(v)
                       else ("-" if not isinstance(v, str) else v) for v in r)]
            for i, r in zip(drives.index, drives.to_numpy(dtype=object))]
    md = (f"# Per drive: `{metric}`\n\n{n} drives; last rows: median, worst, and how many "
          "drives are worse than GPS alone (ratio columns: how many exceed 1).\n\n"
          f"{Table('', cols, rows).to_markdown()}\n")
    return write_files(out_dir, {"drives.csv": drives.to_csv().encode(),
                                 "drives.md": md.encode()})
