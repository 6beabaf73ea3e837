"""Robustness table: each fault preset x sensor set, against the same run without the fault.

Usage::

    python benchmarks/faults_table.py --out /tmp/odo_b                 # synthetic + raw 0020
    python benchmarks/faults_table.py --out /tmp/odo_b --only synthetic
    python benchmarks/faults_table.py --out /tmp/odo_b --only raw0020

For every (drive, fault, sensor set, fused or single model) it prints the fault-window error
(RMSE and max inside the window, RMSE over the 10 s after it), the same figures of the clean
run (``faults=none``) over the same window, and the whole-run ATE RMSE of both. Runs go
through the cached pipeline (``odofuse.pipeline.app.execute``) sharing ``<out>/cache``, so a
rerun only reads the cache.

Fault windows must fit the drive: the synthetic default drive is 30 s (3 s at rest), so the
GPS outage is ``faults=gps_outage_synthetic`` ([8, 28] s, 20 s), the vision blackout
[10, 15] s, the IMU bias step at 10 s (window: the 10 s after it); the shared raw
drive 2011_09_30_drive_0020 (110 s) uses the presets as they are (outage [15, 35] s).
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from odofuse.__main__ import CONF_DIR
from odofuse.core.faults import FaultParams
from odofuse.core.faults import window_errors as _window_errors
from odofuse.core.metrics import associate_by_time
from odofuse.pipeline.app import execute
from odofuse.pipeline.config import register_configs
from odofuse.pipeline.schema import to_params

RAW = Path(os.environ.get("ODOFUSE_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared"
                        / "data")) / "kitti" / "raw"

DRIVES: dict[str, dict[str, Any]] = {
    "synthetic": {
        "base": [],
        "sensors": ["vision_imu_gps", "imu_gps"],
        "faults": {
            "gps_outage": ["faults=gps_outage_synthetic"],
            "gps_jumps": ["faults=gps_jumps"],
            "vision_blackout": ["faults=vision_blackout"],
            "imu_bias": ["faults=imu_bias"],
            "imu_noise": ["faults=imu_noise"],
        },
    },
    "raw0020": {
        "base": ["dataset=kitti_raw", f"dataset.root={RAW}", "dataset.date=2011_09_30",
                 "dataset.drive=0020"],
        "sensors": ["imu_gps", "imu", "gps"],
        "faults": {
            "gps_outage": ["faults=gps_outage"],
            "gps_jumps": ["faults=gps_jumps"],
            "imu_bias": ["faults=imu_bias"],
            "imu_noise": ["faults=imu_noise"],
        },
    },
}


def compose_plain(overrides: list[str]) -> dict[str, Any]:
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        cfg = compose("config", overrides=overrides)
    return OmegaConf.to_container(cfg, resolve=True)


def run_metrics(overrides: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    plain = compose_plain(overrides)
    results, _ = execute(plain, wanted=("metrics",))
    return plain, results["metrics"]


def _fmt(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.2f}"


def window_figures(metrics: dict[str, Any], model: str, faults: FaultParams,
                   t0_s: float) -> dict[str, float]:
    est, ref = associate_by_time(metrics["trajectories"][model], metrics["ground_truth"],
                                 max_diff_s=0.02)
    return _window_errors(est, ref, faults, t0_s)


def table(drive: str, out: Path) -> list[str]:
    spec = DRIVES[drive]
    rows = ["| drive | fault | sensors | model | window | during RMSE m (clean) | during max m "
            "(% of dist) | after 10 s RMSE m (clean) | ATE RMSE m fault (clean) | rise % "
            "| GPS rejected |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    base = [f"paths.output_dir={out}", "runtime.progress=false", *spec["base"]]
    for sensors in spec["sensors"]:
        _, clean = run_metrics([*base, f"sensors={sensors}", "faults=none"])
        for fault, over in spec["faults"].items():
            plain, faulty = run_metrics([*base, f"sensors={sensors}", *over])
            fp = to_params(FaultParams, plain["faults"])
            t0 = float(faulty["trajectories"][next(iter(faulty["trajectories"]))].t_s[0])
            for model, figs in faulty["models"].items():
                ref = clean["models"][model]
                cw = window_figures(clean, model, fp, t0)
                # recomputed (not read from the cached metrics) so the table never shows
                # figures of an older metrics version
                figs = {**figs, **window_figures(faulty, model, fp, t0)}
                windows = [(s, k, w) for s, ws in fp.windows().items() for k, w in enumerate(ws)]
                a, b = figs.get("ate_rmse_m"), ref.get("ate_rmse_m")
                rise = 100.0 * (a - b) / b if a is not None and b else float("nan")
                for sensor, k, (lo, hi) in windows or [("-", 0, (math.nan, math.nan))]:
                    n = f"fault_{sensor}{k}"
                    during = figs.get(f"{n}_during_rmse_m")
                    rows.append(
                        f"| {drive} | {fault} | {sensors} | {model} | [{lo:g}, {hi:g}] s "
                        f"| {_fmt(during)} ({_fmt(cw.get(f'{n}_during_rmse_m'))}) "
                        f"| {_fmt(figs.get(f'{n}_during_max_m'))} "
                        f"({_fmt(figs.get(f'{n}_during_max_pct'))} %) "
                        f"| {_fmt(figs.get(f'{n}_after10s_rmse_m'))} "
                        f"({_fmt(cw.get(f'{n}_after10s_rmse_m'))}) "
                        f"| {_fmt(a)} ({_fmt(b)}) | {_fmt(rise)} "
                        f"| {_fmt(figs.get('gps_rejected'))} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/odo_b"),
                    help="output folder (its cache/ is reused)")
    ap.add_argument("--only", choices=sorted(DRIVES), action="append",
                    help="drives to run (default all)")
    args = ap.parse_args()
    for drive in args.only or list(DRIVES):
        if drive == "raw0020" and not RAW.is_dir():
            print(f"skipping raw0020: {RAW} is absent")
            continue
        print("\n".join(table(drive, args.out.resolve())))
        print()


if __name__ == "__main__":
    main()
