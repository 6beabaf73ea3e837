"""Is the causal IMU+GPS covariance consistent on short real drives? Many GPS noise draws.

Issue 27 item 5 asks the causal GPS-fused tracks' 3-sigma coverage to lie in [0.95, 0.999]
on every real drive. On a drive of a few seconds one draw of the GPS noise decides it: the
errors of neighbouring frames are nearly the same, so a consistent filter puts every frame
inside its 3-sigma ellipsoid (coverage 1.000) more often than not. Every drive of
``bench_drives.py`` draws its fixes from the same ``seed``, so their figures are not
independent draws either. This benchmark runs ``sensors=imu_gps gps.sigma_m=1.5`` (as
``bench_drives.py`` does) on the first ``--drives`` OXTS drives with fewer than
``--max-records`` records, each with ``--seeds`` seeds, and prints:

- per frame index since the start, the mean causal position NEES (3 for a consistent
  filter), per axis of the output frame (cam0 of the first frame: x right, y down, z
  forward; 1 each), and the RMS of the filter's sigma against the RMS of the error;
- the pooled 3-sigma coverage (0.971 for a consistent filter: the chi-square(3) quantile of
  9), and the fraction of runs whose own coverage is 1.000 and in [0.95, 0.999].

    python benchmarks/bench_consistency.py
    python benchmarks/bench_consistency.py --seeds 10 --drives 3 --max-records 60
"""

from __future__ import annotations

import argparse
import logging
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

BINS = (0, 5, 10, 20, 40, 80, 150, 100000)
"""Frame-index bins of the per-frame table."""


def causal_errors(root: Path, date: str, drive: str, seed: int, cache: Path
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) causal IMU+GPS position errors (m) and (N, 3, 3) covariances (m^2) of one
    drive and seed, in the scored output frame, frames without truth left out."""
    import bench_drives

    from odofuse.core.metrics import associate_by_time
    from odofuse.pipeline.app import execute

    logging.getLogger("odofuse").setLevel(logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        plain = bench_drives.compose(root, date, drive, cache, Path(tmp), [f"seed={seed}"])
        arts, _ = execute(plain, ("metrics",))
    m = arts["metrics"]
    track, cov = m["trajectories"]["imu_gps.causal"], m["covariances"]["imu_gps.causal"]
    est, ref = associate_by_time(track, m["ground_truth"], max_diff_s=0.02)
    return est.p_world_m - ref.p_world_m, cov.cov_m2[np.searchsorted(track.t_s, est.t_s)]


def summarise(runs: list[tuple[np.ndarray, np.ndarray]]) -> list[str]:
    """The table lines of :data:`BINS` and the coverage lines over ``runs``."""
    from fusion_checks import COVERAGE_RANGE

    from odofuse.core.consistency import CHI2_3DOF_3SIGMA_COVERAGE, MAHALANOBIS2_3SIGMA, nees

    lo_ok, hi_ok = COVERAGE_RANGE
    lines = ["| frames | samples | NEES (3) | per axis (1 each) | sigma RMS m | error RMS m |",
             "|---|---:|---:|---|---|---|"]
    d2 = [nees(e, c) for e, c in runs]
    for lo, hi in zip(BINS[:-1], BINS[1:]):
        sel = [(e[lo:hi], c[lo:hi], n[lo:hi]) for (e, c), n in zip(runs, d2) if len(e) > lo]
        if not sel:
            continue
        e = np.concatenate([s[0] for s in sel])
        c = np.concatenate([s[1] for s in sel])
        n = np.concatenate([s[2] for s in sel])
        var = np.einsum("nii->ni", c)
        axes = " / ".join(f"{x:.2f}" for x in np.mean(e**2 / var, axis=0))
        sig = " / ".join(f"{x:.3f}" for x in np.sqrt(np.mean(var, axis=0)))
        err = " / ".join(f"{x:.3f}" for x in np.sqrt(np.mean(e**2, axis=0)))
        lines.append(f"| {lo}-{min(hi, max(len(r[0]) for r in runs)) - 1} | {len(n)} | "
                     f"{n.mean():.2f} | {axes} | {sig} | {err} |")
    inside = np.array([float(np.mean(n <= MAHALANOBIS2_3SIGMA)) for n in d2])
    pooled = float(np.mean(np.concatenate(d2) <= MAHALANOBIS2_3SIGMA))
    in_band = float(np.mean((inside >= lo_ok) & (inside <= hi_ok)))
    lines += ["", f"{len(runs)} runs; pooled 3-sigma coverage {pooled:.3f} "
              f"({CHI2_3DOF_3SIGMA_COVERAGE:.3f} if consistent); runs at 1.000: "
              f"{np.mean(inside >= 1.0):.2f}; runs in [{lo_ok}, {hi_ok}]: {in_band:.2f}; "
              f"mean NEES over all frames {np.concatenate(d2).mean():.2f} (3)"]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=REPO.parent / "shared/data/kitti/raw")
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--drives", type=int, default=6)
    ap.add_argument("--max-records", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cache-dir", type=Path, default=None)
    args = ap.parse_args(argv)
    import bench_drives
    from joblib import Parallel, delayed

    def records(d: tuple[str, str]) -> int:
        return bench_drives.oxts_records(args.root, *d)

    drives = [d for d in bench_drives.find_drives(args.root)
              if records(d) < args.max_records][:args.drives]
    if not drives:
        print(f"no OXTS drive under {args.root} has fewer than {args.max_records} records")
        return 1
    with tempfile.TemporaryDirectory(prefix="bench_consistency_") as tmp:
        cache = args.cache_dir or Path(tmp) / "cache"
        runs = Parallel(n_jobs=args.jobs)(
            delayed(causal_errors)(args.root, date, drive, seed, cache)
            for date, drive in drives for seed in range(args.seeds))
    print("drives: " + ", ".join(f"{a}_{b} ({records((a, b))} records)" for a, b in drives)
          + f"; seeds 0-{args.seeds - 1}; sensors=imu_gps gps.sigma_m=1.5; causal track")
    print("\n".join(summarise(runs)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
