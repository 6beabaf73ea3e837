"""Can the joint filter take VO's noise from its own VO innovations instead of the truth?

Issue 27 item 4 names "noise estimated online" as one way for the default run to use no
ground truth of the drive it scores, as the GPS position random walk is taken from the GPS
innovations (decision 0017). For each stereo drive of ``benchmarks/bench_fusion_drives.py``
(the pipeline up to ``calibration``, shared cache) this finds the VO sigmas, translation
``s_t`` (m per step, each axis) and rotation ``s_r`` (rad per step, each axis), that
maximise the log-likelihood of the VO innovations of a causal vision+IMU run
(``info["vo_loglik"]`` of :func:`odofuse.fusion.joint.run_joint`: no ground truth in it), by
a Nelder-Mead search in ``log s``. It prints them beside the sigmas that ``sigma=ground_truth``
measures on the drive, with the log-likelihood of each, then scores vision+IMU (smoothed
and causal: ATE m, end heading error deg, 3-sigma coverage) with each, through the pipeline
(the estimated sigmas go in as ``sigma=manufacturer`` figures). ``--set`` overrides apply to
every run; ``--set fusion.joint.vo.gyro_priors=imu`` keeps the gyro at its own grade
(decision 0021).

    python experiments/vo_noise_from_innovations.py
    python experiments/vo_noise_from_innovations.py --set fusion.joint.vo.gyro_priors=imu
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "experiments"))

from _vo_runs import add_drive_options  # noqa: E402

SEARCH_M = (1e-6, 1.0)
SEARCH_RAD = (1e-7, 0.1)
"""Bounds of the search (the log-likelihood may keep rising towards a sigma of zero)."""


def vo_loglik(inputs: Any, params: Any, s_t_m: float, s_r_rad: float) -> float:
    """The VO innovation log-likelihood of a causal vision+IMU run with these sigmas."""
    from odofuse.core.sigma import SensorSigma
    from odofuse.fusion.joint import run_joint

    sig = SensorSigma(float(s_t_m), float(s_r_rad), "estimated", "VO innovations")
    run = dataclasses.replace(inputs, sigmas={**inputs.sigmas, "vision": sig})
    causal = dataclasses.replace(params, smoother=dataclasses.replace(params.smoother,
                                                                      enabled=False))
    return float(run_joint(run, causal, frozenset({"vision", "imu"})).info["vo_loglik"])


def ml_sigmas(inputs: Any, params: Any, start: tuple[float, float]
              ) -> tuple[float, float, float, int]:
    """``(s_t_m, s_r_rad, loglik, evaluations)`` at the maximum, within the bounds."""
    lo = np.log([SEARCH_M[0], SEARCH_RAD[0]])
    hi = np.log([SEARCH_M[1], SEARCH_RAD[1]])

    def cost(x: np.ndarray) -> float:
        s_t, s_r = np.exp(np.clip(x, lo, hi))
        return -vo_loglik(inputs, params, s_t, s_r)

    res = minimize(cost, np.log(start), method="Nelder-Mead",
                   options={"xatol": 0.05, "fatol": 0.5, "maxfev": 120})
    s_t, s_r = np.exp(np.clip(res.x, lo, hi))
    return float(s_t), float(s_r), float(-res.fun), int(res.nfev)


def scored(words: list[str], cache: Path, out: Path) -> str:
    """Vision+IMU's figures, smoothed and causal, of one pipeline run."""
    import bench_fusion_drives as bench

    models, _ = bench.run_models(bench.with_sensors(words, "vision_imu"), cache, out)
    cells = []
    for m in ("vision_imu", "vision_imu.causal"):
        f = [bench.figure(models, m, k) for k in ("ate_rmse_m", "heading_end_error_deg",
                                                     "pos_3sigma_coverage")]
        cells.append(f"{f[0]:.3f} / {f[1]:.3f} / {f[2]:.2f}")
    return " | ".join(cells)


def _bounded(sigma: float, bounds: tuple[float, float]) -> str:
    """A sigma in milli-units, or where the search ended at its lower bound, that bound."""
    if sigma <= 1.01 * bounds[0]:
        return f"<= {1e3 * bounds[0]:.0e} (bound)"
    return f"{1e3 * sigma:.3g}"


def main(argv: list[str] | None = None) -> int:
    import bench_fusion_drives as bench

    from odofuse.pipeline.app import execute
    from odofuse.pipeline.fusion_params import fusion_params, platform_settings
    from odofuse.pipeline.steps.fusion import fusion_inputs

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_drive_options(ap)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    cache = args.cache.resolve()
    print(f"overrides: {' '.join(args.set) or 'none'}\n")
    print("| drive | sigmas | s_t mm | s_r mrad | VO loglik | evaluations | vision+IMU "
          "ATE / heading / coverage | causal |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for drive in bench.DRIVES:
        if drive.name not in args.drives.split(","):
            continue
        words = drive.words(args.data.resolve()) + args.set
        with tempfile.TemporaryDirectory() as tmp:
            cfg = bench.compose(words, cache, Path(tmp))
            arts, _ = execute(cfg, ("dataset", "vo", "imu", "gps", "calibration"))
            ds, cal = arts["dataset"], arts["calibration"]
            params = platform_settings(fusion_params(cfg["fusion"]), ds.platform)[0].settings
            inputs = fusion_inputs(ds, arts["vo"], arts["imu"], arts["gps"], cal,
                                   fuses_gps=False)
            truth = cal.sigmas["vision"]
            ll_truth = vo_loglik(inputs, params, truth.position_m, truth.orientation_rad)
            s_t, s_r, ll, n = ml_sigmas(inputs, params, (truth.position_m,
                                                         truth.orientation_rad))
            row_truth = scored(words, cache, Path(tmp))
            row_ml = scored(words + ["sigma=manufacturer", f"sigma.vision_position_m={s_t}",
                                     f"sigma.vision_orientation_rad={s_r}"], cache, Path(tmp))
        print(f"| {drive.name} | ground truth | {1e3 * truth.position_m:.2f} | "
              f"{1e3 * truth.orientation_rad:.3f} | {ll_truth:.1f} | - | {row_truth} |")
        print(f"| {drive.name} | VO innovations | {_bounded(s_t, SEARCH_M)} | "
              f"{_bounded(s_r, SEARCH_RAD)} | "
              f"{ll:.1f} | {n} | {row_ml} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
