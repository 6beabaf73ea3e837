"""Hydra callback: one summary table across all jobs of a sweep, written when it ends.

A job that failed is a row of the table saying why (:func:`sweep_table`), and the sweep's
outcome (:data:`LAST_SWEEP`) gives ``python -m odofuse`` its non-zero exit code.
"""

from __future__ import annotations

import json
import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

__all__ = ["LAST_SWEEP", "SWEEP_DIR", "SweepOutcome", "SweepSummary", "sweep_outcome",
           "sweep_table", "write_sweep_summary"]

log = logging.getLogger("odofuse")


def _overrides(job_dir: Path) -> dict[str, str]:
    path = job_dir / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return {}
    out = {}
    for item in yaml.safe_load(path.read_text()) or []:
        key, _, value = str(item).partition("=")
        out[key.lstrip("+~")] = value
    return out


def sweep_table(sweep_dir: Path) -> Any:
    """A pandas DataFrame: one row per (job, sensor model); columns = overrides + metrics.

    When a job failed (``failed.json``, see :mod:`odofuse.pipeline.job_status`) it has one
    row with its overrides, ``model`` and the metrics empty, and the table gains the text
    columns ``status`` (``"ok"`` or ``"failed"``) on every row and ``error`` (the one-line
    reason) on the failed ones. Without a failure neither is there.
    """
    import pandas as pd

    from odofuse.pipeline.job_status import read_failure

    rows = []
    failed = False
    for job in sorted((p for p in sweep_dir.iterdir() if p.is_dir()), key=_job_order):
        metrics_path = job / "metrics.json"
        base = {"job": job.name, **_overrides(job)}
        if metrics_path.is_file():
            doc = json.loads(metrics_path.read_text())
            for model, figures in doc.get("models", {}).items():
                rows.append({**base, "status": "ok", "model": model, **figures})
        elif (failure := read_failure(job)) is not None:
            failed = True
            rows.append({**base, "status": "failed", "error": failure["error"]})
    table = pd.DataFrame(rows)
    if failed:
        status = ["status", "error"]  # odofuse.report._jobs.STATUS_COLUMNS
        return table[["job", *[c for c in table.columns if c not in ("job", *status)],
                      *status]]
    return table.drop(columns=["status"], errors="ignore")


def _job_order(job: Path) -> tuple[int, str]:
    """Jobs in their number order (``2`` before ``10``), other names after."""
    return (int(job.name), "") if job.name.isdigit() else (1 << 30, job.name)


def write_sweep_summary(sweep_dir: Path) -> dict[str, Path]:
    """Write ``summary.csv``, ``summary.md`` (and the report's HTML/plot) into ``sweep_dir``.

    A failed job is a row of ``summary.csv`` and a line of the pages saying why.
    """
    from odofuse.report import write_sweep_report
    from odofuse.report._jobs import split_failed
    from odofuse.report.sweep_report import write_drive_summary

    table = sweep_table(sweep_dir)
    if table.empty:
        log.warning("sweep %s: no job wrote metrics.json", sweep_dir)
        return {}
    paths = write_sweep_report(sweep_dir, table)  # titled by the sensors that ran
    if not split_failed(table)[0].empty:
        paths.update(write_drive_summary(sweep_dir, table))
    log.info("sweep summary: %s", ", ".join(str(p) for p in paths.values()))
    return paths


@dataclass(frozen=True)
class SweepOutcome:
    """How the last sweep of this process ended: its folder and its failed jobs."""

    sweep_dir: Path
    n_jobs: int
    failures: tuple[tuple[str, dict[str, Any]], ...]  # (job folder name, failed.json)

    @property
    def exit_code(self) -> int:
        """0, or the exit code of the failures: 130 if one was interrupted, 2 if all were
        input errors, else 1."""
        kinds = {f.get("kind") for _, f in self.failures}
        if not kinds:
            return 0
        if "interrupted" in kinds:
            return 130
        return 2 if kinds == {"input"} else 1


SWEEP_DIR: list[Path] = []
"""The folder of the sweep this process started (set when it starts)."""
LAST_SWEEP: list[SweepOutcome] = []
"""Set by :class:`SweepSummary` when a sweep ends; ``odofuse.__main__`` exits with its code."""


def sweep_outcome(sweep_dir: Path) -> SweepOutcome:
    """The failed jobs (``failed.json``) and the job count of a sweep folder."""
    from odofuse.pipeline.job_status import read_failure

    jobs = sorted((p for p in Path(sweep_dir).iterdir()
                   if p.is_dir() and (p / ".hydra").is_dir()), key=_job_order) \
        if Path(sweep_dir).is_dir() else []
    failures = tuple((p.name, f) for p in jobs if (f := read_failure(p)) is not None)
    return SweepOutcome(Path(sweep_dir), len(jobs), failures)


def end_idle_workers() -> bool:
    """Kill the joblib launcher's idle worker processes now; True if any were alive.

    Once a sweep's jobs are done, loky keeps its workers for reuse and, at interpreter exit,
    asks each to shut down and joins it: about a second on 2 cores, after all the work (see
    ``benchmarks/bench_pipeline.py --sweep-only``). No launcher is called again in this
    process, so nothing waits for them. Does nothing without a loky executor (a 1-job sweep,
    the Ray launcher).
    """
    mod = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(mod, "_executor", None)
    if executor is None or not getattr(executor, "_processes", None):
        return False
    executor.shutdown(wait=True, kill_workers=True)
    return True


class SweepSummary(Callback):
    """Registered in ``conf/config.yaml`` under ``hydra.callbacks``."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        # where the sweep goes: a sweep whose overrides fail to compose leaves nothing there
        SWEEP_DIR[:] = [Path(config.hydra.sweep.dir)]

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        end_idle_workers()
        sweep_dir = Path(config.hydra.sweep.dir)
        LAST_SWEEP[:] = [sweep_outcome(sweep_dir)]  # first: the exit code must not be lost
        if config.get("mode", "run") != "run":
            return
        write_sweep_summary(sweep_dir)
