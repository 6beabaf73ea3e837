"""Fusion benchmarks: particle-filter throughput and estimator run times on KITTI drive 0020.

Usage::

    python benchmarks/bench_fusion.py [--kitti-root ../shared/data/kitti] [--steps 200]

Throughput counts particle-updates per second of one full filter step on (N, 3) particles:
predict (additive Gaussian motion), Gaussian log-likelihood weighting, systematic
resampling every step, weighted mean; single-threaded numpy. It reports the best of
``--repeats`` runs (least disturbed by other processes) and the machine's load average, for
the library's functions and, in the same run, for the reference implementation kept in
``tests/fusion/test_pf.py`` (the code before the speed work; the test pins that both give
the same output for the same seed), with their ratio. Target: >= 2e7 updates/s at 1e4.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # for tests.fusion.drive0020 (the drive-0020 input builder)

from odofuse.fusion import pf, run_fusion  # noqa: E402


def library_step(x: np.ndarray, w: np.ndarray, motion: np.ndarray, z: np.ndarray,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """One predict + weight + resample + estimate step with ``odofuse.fusion.pf``."""
    x = pf.predict(x, motion, 0.1, rng)
    w = pf.normalise_log_weights(np.log(w) + pf.log_likelihood_gaussian(x, z, 0.5))
    x, w, _ = pf.resample_if_needed(x, w, rng, "systematic", 1.0)
    pf.estimate_mean(x, w)
    return x, w


def reference_step_fn() -> Callable[..., tuple[np.ndarray, np.ndarray]] | None:
    """The same step with the reference implementation of the tests (None without them)."""
    try:
        from tests.fusion.test_pf import reference_step
    except ImportError:  # test extras (filterpy, hypothesis) not installed
        return None

    def step(x: np.ndarray, w: np.ndarray, motion: np.ndarray, z: np.ndarray,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        x, w, _ = reference_step(x, w, motion, z, 0.1, 0.5, rng)
        return x, w

    return step


def pf_throughput(n_particles: int, steps: int, rng: np.random.Generator,
                  step: Callable[..., tuple[np.ndarray, np.ndarray]] = library_step) -> float:
    """Particle-updates per second of predict + weight + resample + estimate."""
    x = rng.normal(size=(n_particles, 3))
    w = np.full(n_particles, 1.0 / n_particles)
    motion = np.array([1.0, 0.1, 0.0])
    z = rng.normal(size=(steps, 3)) + np.arange(steps)[:, None] * motion
    t0 = time.perf_counter()
    for k in range(steps):
        x, w = step(x, w, motion, z[k], rng)
    return n_particles * steps / (time.perf_counter() - t0)


def bench_estimators(kitti_root: Path) -> None:
    from tests.fusion.drive0020 import drive0020_inputs, rmse_2d_m

    inputs, truth = drive0020_inputs(kitti_root, seed=0)
    names = ["joint", "cascade", "ekf", "ukf"]
    if importlib.util.find_spec("gtsam") is not None:
        names.append("gtsam")
    print(f"\nestimators on KITTI raw 2011_09_30_drive_0020 ({inputs.n} frames), IMU + GPS "
          "(1.5 m/axis, seed 0)")
    print(f"{'estimator':<10} {'seconds':>8} {'frames/s':>9} {'2-D RMSE (m)':>13}")
    for name in names:
        t0 = time.perf_counter()
        res = run_fusion(inputs, name, None, {"imu", "gps"}, np.random.default_rng(0))
        dt = time.perf_counter() - t0
        err = rmse_2d_m(res.trajectory.p_world_m, truth.p_world_m)
        print(f"{name:<10} {dt:8.3f} {inputs.n / dt:9.0f} {err:13.3f}")
    if "gtsam" not in names:
        print("gtsam      (not installed: pip install odofuse[gtsam])")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kitti-root", type=Path, default=REPO.parent / "shared" / "data" / "kitti")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"load average (1, 5, 15 min): {os.getloadavg()}; cores: {os.cpu_count()}"
          " -- timings on a shared machine are pessimistic")
    ref = reference_step_fn()
    print(f"{'particles':>10} {'updates/s':>12} {'ms/step':>9} {'reference':>12} {'ratio':>6}")
    rng = np.random.default_rng(0)
    for n in (10**3, 10**4, 10**5):
        steps = max(10, args.steps * 1000 // max(n, 1000) if n > 10**4 else args.steps)
        best, best_ref = 0.0, float("nan")
        for _ in range(args.repeats):  # interleaved, so both see the same machine load
            best = max(best, pf_throughput(n, steps, rng))
            if ref is not None:
                r = pf_throughput(n, steps, rng, ref)
                best_ref = r if not best_ref >= r else best_ref
        print(f"{n:>10d} {best:12.3e} {1e3 * n / best:9.3f} {best_ref:12.3e} "
              f"{best / best_ref:6.2f}")
    if (args.kitti_root / "raw").is_dir():
        bench_estimators(args.kitti_root)
    else:
        print(f"\n(no KITTI data at {args.kitti_root}: estimator timings skipped)")


if __name__ == "__main__":
    main()
