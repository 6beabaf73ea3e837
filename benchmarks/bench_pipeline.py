"""Pipeline benchmark: cold vs warm run of the default job, and a 4-job sweep on 1 vs 2 cores.

Usage::

    python benchmarks/bench_pipeline.py            # default run (300-frame synthetic drive)
    python benchmarks/bench_pipeline.py --quick    # a 60-frame drive, for a fast look
    python benchmarks/bench_pipeline.py --sweep-only --machine   # + the machine's own scaling

Prints seconds, the warm/cold ratio (the target is under 5 %) and the sweep speed-up of
``hydra.launcher.n_jobs=2`` over ``n_jobs=1``. Every run uses a fresh output folder.

For each sweep it also splits the wall time into the jobs' own work (the step seconds in each
job's ``steps.json``; with 2 jobs, the larger of the two workers' sums, i.e. the makespan of
the order joblib ran them in) and the rest: Hydra's start, worker start and imports, the gaps
between jobs, the sweep summary and the exit. The speed-up with the 1-job overhead in both
is what a launcher with no extra cost would reach.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

QUICK = [
    "dataset.synthetic.route.n_frames=60", "dataset.synthetic.camera.image_width_px=620",
    "dataset.synthetic.camera.image_height_px=188", "dataset.synthetic.camera.fx_px=359.4",
    "dataset.synthetic.camera.fy_px=359.4", "dataset.synthetic.camera.cx_px=309.5",
    "dataset.synthetic.camera.cy_px=93.5", "dataset.synthetic.route.rest_start_s=1.0",
]


def odofuse(args: list[str], out: Path) -> float:
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(out), "CI": "1"}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "odofuse", *args], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def job_seconds(sweep_out: Path) -> list[tuple[float, float]]:
    """``(end, steps seconds)`` of each job of the sweep under ``sweep_out`` (end: the
    modification time of its ``steps.json``, s since the epoch)."""
    out = []
    for steps in sorted(sweep_out.glob("multirun/*/*/*/steps.json")):
        rows = json.loads(steps.read_text())
        out.append((steps.stat().st_mtime, sum(float(r["seconds"]) for r in rows)))
    return out


def makespan_s(jobs: list[tuple[float, float]], n_workers: int) -> float:
    """Job work on the critical path: jobs assigned in order of their end times to the
    worker that frees first (how joblib feeds them)."""
    free = [0.0] * n_workers
    for _, sec in sorted(jobs):
        i = free.index(min(free))
        free[i] += sec
    return max(free)


def _python_loop(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i % 7
    return s


def _numpy_sorts(n: int) -> float:
    import numpy as np

    a = np.random.default_rng(0).random((400, 400)).astype(np.float32)
    for _ in range(n):
        a = np.sort(a, axis=1) + 0.0
    return float(a[0, 0])


def machine_scaling() -> None:
    """What 2 processes gain over 1 on this machine for CPU-bound work with no overhead of
    odofuse's: the same loop twice in a row against once in each of 2 processes (the pool's
    start included, about 0.2 s)."""
    import multiprocessing as mp

    for fn, n, what in ((_python_loop, 40_000_000, "pure-Python loop"),
                        (_numpy_sorts, 6000, "numpy sorts of a 400x400 array")):
        t0 = time.perf_counter()
        fn(n)
        fn(n)
        serial = time.perf_counter() - t0
        t0 = time.perf_counter()
        with mp.get_context("spawn").Pool(2) as pool:
            pool.map(fn, [n, n])
        parallel = time.perf_counter() - t0
        print(f"machine: {what}: 2 in a row {serial:5.2f} s, 2 processes {parallel:5.2f} s: "
              f"{serial / parallel:4.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 60-frame half-size drive")
    ap.add_argument("--sweep-only", action="store_true", help="only the n_jobs=1 vs 2 sweep")
    ap.add_argument("--machine", action="store_true",
                    help="also time plain CPU-bound loops in 1 vs 2 processes (the machine's "
                         "own ceiling for the sweep speed-up)")
    args = ap.parse_args()
    if args.machine:
        machine_scaling()
    size = QUICK if args.quick else []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        if not args.sweep_only:
            cold = odofuse(["sensors=vision_imu_gps", *size], out)
            warm = odofuse(["sensors=vision_imu_gps", *size], out)
            print(f"default run   cold {cold:8.2f} s   warm {warm:6.2f} s   "
                  f"warm/cold {100 * warm / cold:5.2f} %  (target < 5 %)")
        times, work = {}, {}
        for n_jobs in (1, 2):
            sweep_out = Path(tmp) / f"sweep{n_jobs}"
            times[n_jobs] = odofuse(["-m", *QUICK, "dataset.seed=1,2,3,4",
                                     "sensors=vision_imu_gps", "runtime.threads=1",
                                     f"hydra.launcher.n_jobs={n_jobs}"], sweep_out)
            jobs = job_seconds(sweep_out)
            work[n_jobs] = makespan_s(jobs, n_jobs)
            print(f"n_jobs={n_jobs}: {times[n_jobs]:6.2f} s = job work {work[n_jobs]:6.2f} s "
                  f"(per job {', '.join(f'{sec:.2f}' for _, sec in sorted(jobs))}) "
                  f"+ the rest {times[n_jobs] - work[n_jobs]:5.2f} s")
        print(f"4-job sweep   n_jobs=1 {times[1]:8.2f} s   n_jobs=2 {times[2]:8.2f} s   "
              f"speed-up {times[1] / times[2]:4.2f}x")
        rest1 = times[1] - work[1]
        print(f"with the n_jobs=1 rest ({rest1:.2f} s) in both: "
              f"{times[1] / (work[2] + rest1):4.2f}x; with no rest at all: "
              f"{work[1] / work[2]:4.2f}x")


if __name__ == "__main__":
    main()
