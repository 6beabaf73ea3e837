"""A sweep table's jobs: their overrides, failures, sensors and fullest fused model.

The table is ``odofuse.pipeline.callbacks.sweep_table``'s: one row per (job, model) with a
``model`` column (or one row per job, without it), the jobs' overrides as text columns and
their metrics as numbers. A sweep with a failed job has two more text columns, ``status``
(``ok``/``failed``) and ``error`` (the one-line reason, on the failed job's only row).
"""

from __future__ import annotations

import pandas as pd

from odofuse.report._models import FULLEST_FIRST, fullest_model, sensors_of, sensors_text

__all__ = ["DRIVE_KEYS", "FULLEST_FIRST", "STATUS_COLUMNS", "drive_key", "fullest_model",
           "job_key", "job_label", "ranking_models", "sensors_of", "sensors_text",
           "split_failed", "split_overrides"]

STATUS_COLUMNS = ("status", "error")
"""Text columns of a sweep with a failed job: not overrides."""
DRIVE_KEYS = ("dataset.drive", "dataset.sequence")
"""Override columns that name a drive: a sweep over one of them gets a per-drive summary."""


def job_key(table: pd.DataFrame) -> pd.Series:
    """Each row's job name (``job`` column, else the row index), as text."""
    if "job" in table.columns:
        return table["job"].astype(str)
    return pd.Series([str(i) for i in table.index], index=table.index)


def _override_columns(table: pd.DataFrame) -> list[str]:
    """The text columns other than ``job``, ``model``, ``status`` and ``error``."""
    return [c for c in table.columns if c not in ("job", "model", *STATUS_COLUMNS)
            and not pd.api.types.is_numeric_dtype(table[c])]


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


def job_label(table: pd.DataFrame) -> pd.Series:
    """``job (k=v, ...)`` from the job name and the overrides that vary between jobs."""
    text, _ = split_overrides(table)
    jobs = job_key(table)
    out = []
    for idx in table.index:
        parts = [f"{c}={table.at[idx, c]}" for c in text if pd.notna(table.at[idx, c])]
        lab = jobs[idx] + (f" ({', '.join(parts)})" if parts else "")
        out.append(lab if len(lab) <= 70 else lab[:67] + "...")
    return pd.Series(out, index=table.index)


def split_failed(table: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(ok rows, failed rows)``; without a ``status`` column every row is ok."""
    if "status" not in table.columns:
        return table, table.iloc[0:0]
    failed = table["status"].astype(str) == "failed"
    return table[~failed], table[failed]


def drive_key(table: pd.DataFrame) -> str | None:
    """The :data:`DRIVE_KEYS` column that varies between the jobs, or None."""
    swept, _ = split_overrides(table)
    return next((k for k in DRIVE_KEYS if k in swept), None)


def ranking_models(table: pd.DataFrame, model: str | None = None) -> dict[str, str]:
    """``{job: model whose figure ranks it}``: ``model`` (None: each job's
    :func:`fullest_model`). Jobs without that model are left out."""
    jobs = job_key(table)
    named = table["model"].where(table["model"].notna(), None)
    out = {}
    for job in dict.fromkeys(jobs):
        models = [str(m) for m in named[jobs == job] if m is not None]
        chosen = fullest_model(models) if model is None else (model if model in models
                                                               else None)
        if chosen is not None:
            out[job] = chosen
    return out
