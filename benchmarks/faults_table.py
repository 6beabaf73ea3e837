"""The fault table of an ``experiment=faults`` sweep: each fault against the clean run.

Usage::

    python -m odofuse experiment=faults hydra.sweep.dir=DIR       # the sweep (18 jobs)
    python benchmarks/faults_table.py DIR                          # prints it, writes DIR/faults.md

The sweep (``conf/experiment/faults.yaml``) runs every fault preset, ``faults=none``
included, for every sensor set; the jobs share one cache. For every (sensor set, fault,
model, fault window; a single-sensor model once, under the first sensor set that has it)
the table gives the error inside the window (RMSE, and the largest
error in % of the distance driven in it) and over the 10 s after it, each beside the
clean job's error over the same window, then the whole-run ATE RMSE of both and the rise,
and the GPS fixes the gate rejected. The faulty job's figures are its ``metrics.json``; the
clean job's window figures are computed from its written trajectories, with the rule the
metrics step uses (:func:`odofuse.core.faults.window_errors`). A clean figure is shown only
where that computation reproduces the faulty job's own ``metrics.json`` to 1e-6, so the two
columns always measure the same thing.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import yaml

from odofuse.core.faults import FaultParams, window_errors
from odofuse.core.metrics import associate_by_time
from odofuse.core.types import Trajectory
from odofuse.io.trajectory_files import read_tum
from odofuse.pipeline.schema import to_params

HEADER = ("| sensors | fault | model | window | during RMSE m (clean) | during max % of distance "
          "| after 10 s RMSE m (clean) | ATE RMSE m (clean) | rise % | GPS rejected |")


def _job(job_dir: Path) -> dict[str, Any]:
    cfg = yaml.safe_load((job_dir / "config.yaml").read_text())
    return {"dir": job_dir, "sensors": cfg["sensors"]["name"],
            "faults": to_params(FaultParams, cfg["faults"]),
            "models": json.loads((job_dir / "metrics.json").read_text())["models"]}


def _tracks(job_dir: Path) -> dict[str, Trajectory]:
    return {p.name.removesuffix(".tum.txt"): read_tum(p)
            for p in sorted((job_dir / "trajectories").glob("*.tum.txt"))}


def file_window_errors(job_dir: Path, faults: FaultParams) -> dict[str, dict[str, float]]:
    """Per model, :func:`window_errors` of ``faults`` from a job's written trajectories."""
    tracks = _tracks(job_dir)
    gt = tracks.pop("ground_truth")
    t0_s = min(float(t.t_s[0]) for t in (gt, *tracks.values()))
    out = {}
    for model, traj in tracks.items():
        est, ref = associate_by_time(traj, gt, max_diff_s=0.02)
        out[model] = window_errors(est, ref, faults, t0_s)
    return out


def _fmt(x: Any) -> str:
    return "-" if x is None or not math.isfinite(float(x)) else f"{float(x):.2f}"


def _count(x: Any) -> str:
    return "-" if x is None or not math.isfinite(float(x)) else str(int(x))


def _same(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return False
    a, b = float(a), float(b)
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-6


def fault_rows(sweep_dir: Path) -> list[str]:
    """The table's markdown lines for the jobs under ``sweep_dir``."""
    jobs = [_job(p.parent) for p in sorted(sweep_dir.glob("*/metrics.json"))]
    clean = {j["sensors"]: j for j in jobs if not j["faults"].active}
    rows = [HEADER, "|---|---|---|---|---|---|---|---|---|---|"]
    seen: set[tuple[str, str]] = set()
    for job in sorted(jobs, key=lambda j: (j["sensors"], j["faults"].name)):
        if not job["faults"].active:
            continue
        ref = clean.get(job["sensors"])
        check = file_window_errors(job["dir"], job["faults"])
        ref_win = file_window_errors(ref["dir"], job["faults"]) if ref else {}
        windows = [(s, k, w) for s, ws in job["faults"].windows().items()
                   for k, w in enumerate(ws)]
        for model, figs in job["models"].items():
            if (job["faults"].name, model) in seen:  # a model of an earlier sensor set
                continue
            seen.add((job["faults"].name, model))
            a = figs.get("ate_rmse_m")
            b = ref["models"].get(model, {}).get("ate_rmse_m") if ref else None
            rise = 100.0 * (a - b) / b if a is not None and b else float("nan")
            for sensor, k, (lo, hi) in windows or [("-", 0, (None, None))]:
                n = f"fault_{sensor}{k}"
                cells = []
                for part in ("during_rmse_m", "after10s_rmse_m"):
                    key = f"{n}_{part}"
                    ok = _same(check.get(model, {}).get(key), figs.get(key))
                    cw = ref_win.get(model, {}).get(key) if ok else None
                    cells.append(f"{_fmt(figs.get(key))} ({_fmt(cw)})")
                rows.append(
                    f"| {job['sensors']} | {job['faults'].name} | {model} "
                    f"| {'-' if lo is None else f'[{lo:g}, {hi:g}] s'} "
                    f"| {cells[0]} | {_fmt(figs.get(f'{n}_during_max_pct'))} | {cells[1]} "
                    f"| {_fmt(a)} ({_fmt(b)}) | {_fmt(rise)} "
                    f"| {_count(figs.get('gps_rejected'))} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir", type=Path, help="the folder of an experiment=faults sweep")
    args = ap.parse_args()
    text = "\n".join(fault_rows(args.sweep_dir)) + "\n"
    (args.sweep_dir / "faults.md").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
