"""How VO's error grows with the horizon it is integrated over, on each stereo drive.

For each drive of ``benchmarks/bench_fusion_drives.py`` (the pipeline up to ``vo``, shared
cache): VO's increments over ``k`` frames against the truth's, each error divided by
``sqrt(k)`` (:func:`odofuse.core.sigma.step_errors`), as RMS per cam0 axis (rotation: x
pitch, y yaw, z roll, mrad; translation: x right, y down, z forward, mm). A white per-frame
error gives the same figure at every horizon; a steady one (a heading drift, a scale error)
grows with it. The pooled rotation and translation sigma at each horizon are what
``sigma.vision_horizon_s`` hands the filters (decision 0030).

    python experiments/vo_error_growth.py [--drives synthetic,kitti06,raw0039,raw0001]
        [--horizons 0,0.5,1,2,4]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "experiments"))

from _vo_runs import add_drive_options, vo_runs  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    from odofuse.core.sigma import horizon_steps, step_errors

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_drive_options(ap)
    ap.add_argument("--horizons", default="0,0.5,1,2,4",
                    help="comma-separated horizons in seconds (0: one frame)")
    args = ap.parse_args(argv)
    horizons = [float(h) for h in args.horizons.split(",")]
    print("| drive | horizon s | frames | rotation RMS / sqrt(k), x y z mrad | pooled mrad | "
          "translation RMS / sqrt(k), x y z mm | pooled mm |")
    print("|---|---:|---:|---|---:|---|---:|")
    for drive, arts in vo_runs(args):
        vo = arts["vo"].trajectory
        gt = arts["dataset"].require_ground_truth()
        n = min(len(vo), len(gt))
        vo, gt = vo.slice(slice(0, n)), gt.slice(slice(0, n))
        for h in horizons:
            k = horizon_steps(vo.t_s, h)
            e_p, e_r = step_errors(vo, gt, "relative", steps=k)
            r = 1e3 * np.sqrt(np.mean(e_r**2, axis=0))
            p = 1e3 * np.sqrt(np.mean(e_p**2, axis=0))
            print(f"| {drive.name} | {h:g} | {k} | {r[0]:.3f} {r[1]:.3f} {r[2]:.3f} | "
                  f"{np.sqrt(np.mean(r**2)):.3f} | {p[0]:.1f} {p[1]:.1f} {p[2]:.1f} | "
                  f"{np.sqrt(np.mean(p**2)):.1f} |")


if __name__ == "__main__":
    main()
