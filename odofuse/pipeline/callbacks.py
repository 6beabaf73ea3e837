"""Hydra callback: one summary table across all jobs of a sweep, written when it ends."""

from __future__ import annotations

import json
import logging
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


class SweepSummary(Callback):
    """Registered in ``conf/config.yaml`` under ``hydra.callbacks``."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if config.get("mode", "run") != "run":
            return
        write_sweep_summary(Path(config.hydra.sweep.dir))
