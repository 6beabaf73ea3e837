"""Pipeline benchmark: cold vs warm run of the default job, and a 4-job sweep on 1 vs 2 cores.

Usage::

    python benchmarks/bench_pipeline.py            # default run (300-frame synthetic drive)
    python benchmarks/bench_pipeline.py --quick    # a 60-frame drive, for a fast look

Prints seconds, the warm/cold ratio (the target is under 5 %) and the sweep speed-up of
``hydra.launcher.n_jobs=2`` over ``n_jobs=1``. Every run uses a fresh output folder.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

QUICK = [
    "dataset.synthetic.n_frames=60", "dataset.synthetic.image_width_px=620",
    "dataset.synthetic.image_height_px=188", "dataset.synthetic.fx_px=359.4",
    "dataset.synthetic.fy_px=359.4", "dataset.synthetic.cx_px=309.5",
    "dataset.synthetic.cy_px=93.5", "dataset.synthetic.rest_start_s=1.0",
]


def odofuse(args: list[str], out: Path) -> float:
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(out), "CI": "1"}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "odofuse", *args], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 60-frame half-size drive")
    ap.add_argument("--sweep-only", action="store_true", help="only the n_jobs=1 vs 2 sweep")
    args = ap.parse_args()
    size = QUICK if args.quick else []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        if not args.sweep_only:
            cold = odofuse(["sensors=vision_imu_gps", *size], out)
            warm = odofuse(["sensors=vision_imu_gps", *size], out)
            print(f"default run   cold {cold:8.2f} s   warm {warm:6.2f} s   "
                  f"warm/cold {100 * warm / cold:5.2f} %  (target < 5 %)")
        times = {}
        for n_jobs in (1, 2):
            sweep_out = Path(tmp) / f"sweep{n_jobs}"
            times[n_jobs] = odofuse(["-m", *QUICK, "dataset.seed=1,2,3,4",
                                     "sensors=vision_imu_gps", "runtime.threads=1",
                                     f"hydra.launcher.n_jobs={n_jobs}"], sweep_out)
        print(f"4-job sweep   n_jobs=1 {times[1]:8.2f} s   n_jobs=2 {times[2]:8.2f} s   "
              f"speed-up {times[1] / times[2]:4.2f}x")


if __name__ == "__main__":
    main()
