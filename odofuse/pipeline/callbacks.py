"""Hydra callback: one summary table across all jobs of a sweep, written when it ends."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import Any

import yaml
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

__all__ = ["SweepSummary", "sweep_table", "write_sweep_summary"]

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
    """A pandas DataFrame: one row per (job, sensor model); columns = overrides + metrics."""
    import pandas as pd

    rows = []
    for metrics_path in sorted(sweep_dir.glob("*/metrics.json"), key=lambda p: p.parent.name):
        job = metrics_path.parent
        doc = json.loads(metrics_path.read_text())
        base = {"job": job.name, **_overrides(job)}
        for model, figures in doc.get("models", {}).items():
            rows.append({**base, "model": model, **figures})
    return pd.DataFrame(rows)


def write_sweep_summary(sweep_dir: Path) -> dict[str, Path]:
    """Write ``summary.csv``, ``summary.md`` (and the report's HTML/plot) into ``sweep_dir``."""
    from odofuse.report import write_sweep_report
    from odofuse.report.sweep_report import write_drive_summary

    table = sweep_table(sweep_dir)
    if table.empty:
        log.warning("sweep %s: no job wrote metrics.json", sweep_dir)
        return {}
    paths = write_sweep_report(sweep_dir, table, title=f"odofuse sweep {sweep_dir.name}")
    paths.update(write_drive_summary(sweep_dir, table))
    log.info("sweep summary: %s", ", ".join(str(p) for p in paths.values()))
    return paths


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

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        end_idle_workers()
        if config.get("mode", "run") != "run":
            return
        write_sweep_summary(Path(config.hydra.sweep.dir))
