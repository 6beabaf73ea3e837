"""Every drive's sensor models side by side, with the fusion checks of issue 27 item 1.

For each drive it runs the library pipeline in-process up to the ``metrics`` step and
prints, per model (smoothed and causal rows), the figures of ``metrics.json``:

    model | ATE RMSE m | KITTI t_err % | end heading error deg | 3-sigma coverage | NEES mean

(``ate_rmse_m``, ``kitti_t_err_pct``, ``heading_end_error_deg``, ``pos_3sigma_coverage``,
``nees_pos_mean``; a blank where a model has no such figure: t_err needs 100 m of path,
the consistency figures a covariance). A ``vision_imu_gps`` run makes no ``imu_gps``
model (``odofuse.fusion.models.fused_models``), so each such drive also runs
``sensors=imu_gps`` with the same overrides and takes ``imu_gps`` from it.

Then the checks (``benchmarks/fusion_checks.py``), PASS / FAIL (``n/a`` where a figure is
missing), on the smoothed rows and again on the causal ones: ``vision_imu`` no worse than
the better of ``vision`` and ``imu`` in ATE, t_err and end heading; ``vision_imu_gps`` no
worse than the better of ``imu_gps`` and ``gps`` in ATE, and no worse than ``vision_imu`` in
t_err and end heading. Then item 1's figures on named drives: vision+IMU's t_err at most
0.85x vision's on 0039 and ``synthetic_long``, its end heading error within 2x IMU alone's
on 0001. Last, whether
the causal IMU+GPS and all-three tracks' 3-sigma coverage lies in [0.95, 0.999] (item 5),
and what the drive can tell of it: the frames of a fused track's error are far from
independent, so a drive is worth ``nees_pos_n_eff`` independent frames
(:mod:`odofuse.core.consistency_support`); over that many, a consistent filter's mean NEES
lies in a 95 % interval about 3, and the verdict says whether the track's does
(``consistent``), lies above it (``overconfident``) or below it (``too wide``).

    python benchmarks/bench_fusion_drives.py                      # every drive
    python benchmarks/bench_fusion_drives.py --quick              # the long drives: 600 frames
    python benchmarks/bench_fusion_drives.py --drives raw0039,raw0001 \\
        --set fusion.joint.vo.gyro_priors=imu --json out.json

``--set`` overrides are applied to every run. All runs share one cache (``--cache``,
default ``outputs/cache`` as ``benchmarks/headline.py``), so a rerun reads every step that
an edit did not change. ``synthetic_long`` renders 2400 frames once (cached);
``synthetic_calib`` is the same drive with VO handed a written calibration with the errors a
real rig's has (``dataset.synthetic.calib_error.*``: the images, IMU and truth use the true
one), where VO's errors are systematic and the truth exact. ``--quick`` scores their frames
0-599 only (``dataset.last=599``), and the output says so. ``synthetic_highway``
(``dataset=synthetic_highway``) is driven at 27 m/s, 2.7 m between frames, with most of its
texture far.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import fusion_checks as fc  # noqa: E402  (the benchmarks folder, put on the path above)

RAW = "dataset=kitti_raw dataset.root={R}/raw"
QUICK_LONG = "dataset.last=599"


@dataclass(frozen=True)
class Drive:
    """One drive: its name, what it is, its overrides (``{R}``: the data root)."""

    name: str
    what: str
    overrides: str

    def words(self, data: Path) -> list[str]:
        return self.overrides.replace("{R}", str(data)).split()


DRIVES: tuple[Drive, ...] = (
    Drive("synthetic", "default synthetic drive (300 frames)", "sensors=vision_imu_gps"),
    Drive("synthetic_long", "long synthetic drive (2400 frames, 620x188)",
          "dataset=synthetic_long sensors=vision_imu_gps"),
    Drive("synthetic_calib", "long synthetic drive, VO handed a real rig's calibration errors "
          "(baseline +0.3 %, principal point +1 px, camera-IMU yaw 0.1 deg)",
          "dataset=synthetic_long dataset.synthetic.calib_error.baseline_pct=0.3 "
          "dataset.synthetic.calib_error.principal_px=1.0 "
          "dataset.synthetic.calib_error.cam_imu_deg=0.1 sensors=vision_imu_gps"),
    Drive("synthetic_highway", "synthetic highway (300 frames at 27 m/s, most texture far)",
          "dataset=synthetic_highway sensors=vision_imu_gps"),
    Drive("kitti06", "KITTI odometry 06, frames 0-50",
          "dataset=kitti_odometry dataset.root={R}/odometry dataset.sequence=06 "
          "dataset.raw_root={R}/raw dataset.last=50 sensors=vision_imu_gps"),
    Drive("raw0039", "raw 2011_09_26 drive 0039 (160 frames)",
          RAW + " dataset.date=2011_09_26 dataset.drive=0039 sensors=vision_imu_gps"),
    Drive("raw0001", "raw 2011_09_26 drive 0001 (54 frames)",
          RAW + " dataset.date=2011_09_26 dataset.drive=0001 sensors=vision_imu_gps"),
    Drive("raw0020", "raw 2011_09_30 drive 0020 (OXTS), IMU+GPS, GPS 1.5 m/axis",
          RAW + " dataset.date=2011_09_30 dataset.drive=0020 sensors=imu_gps gps.sigma_m=1.5"),
)
LONG_DRIVES = frozenset({"synthetic_long", "synthetic_calib"})  # what --quick shortens
MODELS = ("vision", "imu", "gps", "vision_imu", "vision_imu.causal", "imu_gps",
          "imu_gps.causal", "vision_imu_gps", "vision_imu_gps.causal")
"""Row order of a drive's table (models a drive lacks are left out, others go last)."""
FIGURES = (("ATE RMSE m", "ate_rmse_m", 3), ("KITTI t_err %", "kitti_t_err_pct", 3),
           ("end heading err deg", "heading_end_error_deg", 3),
           ("3-sigma coverage", "pos_3sigma_coverage", 3), ("NEES mean", "nees_pos_mean", 2))
def drive_table(models: Mapping[str, Mapping[str, Any]]) -> str:
    """The markdown table of one drive's models (:data:`MODELS` order, then the rest)."""
    order = [m for m in MODELS if m in models] + sorted(set(models) - set(MODELS))
    lines = ["| model | " + " | ".join(c for c, _, _ in FIGURES) + " |",
             "|---|" + "---:|" * len(FIGURES)]
    for m in order:
        cells = [fc.cell(fc.figure(models, m, key), d) for _, key, d in FIGURES]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compose(overrides: list[str], cache: Path, out_dir: Path) -> dict[str, Any]:
    """The resolved plain config of one run."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    from odofuse.__main__ import CONF_DIR
    from odofuse.pipeline.config import register_configs

    register_configs()
    words = [*overrides, f"paths.output_dir={out_dir}", f"paths.cache_dir={cache}",
             "runtime.progress=false"]
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        cfg = hydra_compose("config", overrides=words)
    plain = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(plain, dict)
    return {str(k): v for k, v in plain.items()}


def run_models(overrides: list[str], cache: Path, out_dir: Path
               ) -> tuple[dict[str, dict[str, Any]], dict[str, Any], dict[str, float]]:
    """``metrics.json``'s ``models`` and ``info`` of one run (the DAG up to ``metrics``),
    and the drive's :func:`heading_floor` from the same run's artefacts."""
    from odofuse.pipeline.app import execute

    cfg = compose(overrides, cache, out_dir)
    arts, _ = execute(cfg, ("metrics",))
    metrics = arts["metrics"]
    floor = heading_floor(arts, float(cfg["imu"]["align_window_s"]))
    return ({m: dict(v) for m, v in metrics["models"].items()}, dict(metrics["info"]), floor)


def heading_floor(arts: Mapping[str, Any], window_s: float) -> dict[str, float]:
    """The heading std (deg) that a run's fixes give a track of exact shape
    (:func:`~odofuse.core.gnss.heading_floor.rigid_fit_heading_sigma_rad`), from the run's
    artefacts ``arts``: the true horizontal positions of the fixes the run uses, at their
    sigma per horizontal axis; over every fix (``heading_sigma_deg``) and over those of the
    first ``window_s`` (``imu.align_window_s``; ``start_heading_sigma_deg``: on a drive
    that moves from its first fix, what the causal track's start knows). NaN where the
    fixes state no sigma; empty where the drive has no GPS."""
    import numpy as np

    from odofuse.core.gnss.heading_floor import rigid_fit_heading_sigma_rad

    truth, used = arts["dataset"].gps, arts.get("gps")
    if truth is None or used is None:
        return {}
    keep = np.isin(truth.t_s, used.fixes.t_s)
    t_s, p_xy_m = truth.t_s[keep], truth.p_enu_m[keep, :2]
    sigma = np.asarray(used.sigma_enu_m, dtype=float).reshape(-1, 3)[:, :2]
    sigma_m = float(np.sqrt(np.mean(sigma**2)))
    start = t_s <= t_s[0] + window_s

    def floor_deg(p: np.ndarray) -> float:
        if not (math.isfinite(sigma_m) and sigma_m > 0):
            return float("nan")
        return math.degrees(rigid_fit_heading_sigma_rad(p, sigma_m))

    return {"n_fixes": float(len(t_s)), "gps_sigma_m": sigma_m,
            "heading_sigma_deg": floor_deg(p_xy_m), "start_window_s": window_s,
            "start_heading_sigma_deg": floor_deg(p_xy_m[start])}


def floor_line(floor: Mapping[str, float], models: Mapping[str, Mapping[str, Any]]) -> str:
    """The drive's GPS heading floor beside vision+IMU's end heading error, or ""."""
    if not floor:
        return ""
    vi = fc.figure(models, "vision_imu", "heading_end_error_deg")
    return (f"GPS heading floor: {floor['heading_sigma_deg']:.3f} deg, the heading std that "
            f"the {floor['n_fixes']:.0f} fixes of {floor['gps_sigma_m']:.2f} m give a track of "
            f"exact shape ({floor['start_heading_sigma_deg']:.3f} deg from those of the first "
            f"{floor['start_window_s']:g} s)"
            + (f"; vision+IMU's end heading error (from the true first pose): {vi:.3f} deg"
               if math.isfinite(vi) else ""))


def imu_line(info: Mapping[str, Any]) -> str:
    """The run's IMU grade, the gyro's yaw bias prior with VO (decision 0031) and its sample
    weight and noise density with VO (decision 0035), or ""."""
    prior = info.get("gyro_yaw_bias_prior")
    if not prior:
        return ""
    line = (f"IMU grade: {info.get('imu_grade') or 'not named'}; the gyro's yaw bias prior "
            f"with VO: {prior['gyro_yaw_bias_sigma_radps']:.2g} rad/s ({prior['source']})")
    gyro = info.get("gyro_with_vo")
    if gyro:
        line += (f"; its end-sample weight {gyro['gyro_end_weight']:g} "
                 f"({gyro['end_weight_source']}) and noise density "
                 f"{gyro['gyro_noise_density_radps_per_sqrt_hz']:.2g} rad/s/sqrt(Hz) "
                 f"({gyro['noise_density_source']})")
    return line


def with_sensors(words: list[str], sensors: str) -> list[str]:
    """``words`` with its ``sensors=`` override replaced by ``sensors``."""
    return [w for w in words if not w.startswith("sensors=")] + [f"sensors={sensors}"]


def run_drive(drive: Drive, data: Path, cache: Path, out_dir: Path, extra: list[str],
              quick: bool) -> dict[str, Any]:
    """One drive: its models' figures (the ``imu_gps`` ones from a companion run where the
    drive's own run makes none), the checks, the overrides and the seconds it took."""
    t0 = time.perf_counter()
    short = quick and drive.name in LONG_DRIVES
    words = drive.words(data) + ([QUICK_LONG] if short else []) + extra
    models, info, floor = run_models(words, cache, out_dir)
    note = ""
    if "vision_imu_gps" in models and "imu_gps" not in models:
        companion, _, _ = run_models(with_sensors(words, "imu_gps"), cache, out_dir)
        for m in ("imu_gps", "imu_gps.causal"):
            if m in companion:
                models[m] = companion[m]
        a = fc.figure(models, "gps", "ate_rmse_m")
        b = fc.figure(companion, "gps", "ate_rmse_m")
        if not math.isclose(a, b, rel_tol=1e-9):
            note = f"the sensors=imu_gps run's GPS differs (ATE {b:.3f} m, this run {a:.3f} m)"
    what = drive.what + (", frames 0-599 only (--quick)" if short else "")
    return {"what": what, "overrides": words, "models": models,
            "checks": fc.checks(models), "checks_causal": fc.checks(models, causal=True),
            "targets": fc.target_checks(drive.name, models),
            "coverage": fc.coverage_checks(models),
            "nees": fc.nees_verdicts(models), "note": note, "imu": imu_line(info),
            "floor": floor,
            "seconds": time.perf_counter() - t0}


def report(results: Mapping[str, Mapping[str, Any]], extra: list[str], quick: bool) -> str:
    """The whole printout: one table per drive, then the checks."""
    parts = [f"overrides on every run: {' '.join(extra) or 'none'}"]
    if quick and LONG_DRIVES & set(results):
        parts.append(f"--quick: {', '.join(sorted(LONG_DRIVES & set(results)))} scored on "
                     f"frames 0-599 only ({QUICK_LONG})")
    for name, res in results.items():
        parts.append(f"## {name}: {res['what']} ({res['seconds']:.0f} s)\n\n"
                     f"`{' '.join(res['overrides'])}`\n\n"
                     + (f"{res['imu']}\n\n" if res.get("imu") else "")
                     + drive_table(res["models"])
                     + (f"\n\n{floor_line(res['floor'], res['models'])}"
                        if res.get("floor") else "")
                     + (f"\n\nnote: {res['note']}" if res["note"] else ""))
    parts.append("## checks (smoothed rows)\n\n" + fc.checks_table(results))
    parts.append("## checks (causal rows)\n\n" + fc.checks_table(results, "checks_causal"))
    parts.append("## item 1's figures on named drives\n\n" + fc.targets_table(results))
    lo, hi = fc.COVERAGE_RANGE
    parts.append(f"## causal 3-sigma coverage in [{lo}, {hi}]\n\n"
                 + fc.coverage_table(results))
    parts.append("## what each drive can tell of the causal consistency\n\n"
                 + fc.nees_table(results))
    return "\n\n".join(parts)


def jsonable(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    return x


def run_arguments(description: str, default_drives: str) -> argparse.ArgumentParser:
    """The options every drive benchmark takes: ``--drives``, ``--data``, ``--cache``,
    ``--set``, ``--json``."""
    names = [d.name for d in DRIVES]
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--drives", default=default_drives,
                    help=f"comma-separated drives among {', '.join(names)}")
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "kitti",
                    help="the folder holding odometry/ and raw/")
    ap.add_argument("--cache", type=Path, default=REPO / "outputs" / "cache")
    ap.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                    help="Hydra override applied to every run (repeatable)")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures there")
    return ap


def wanted_drives(ap: argparse.ArgumentParser, drives: str) -> list[str]:
    """The names of ``--drives``; an unknown one is an argparse error naming the known."""
    names = [d.name for d in DRIVES]
    wanted = [w for w in drives.split(",") if w]
    unknown = sorted(set(wanted) - set(names))
    if unknown:
        ap.error(f"--drives: unknown {', '.join(unknown)} (known: {', '.join(names)})")
    return wanted


def main(argv: list[str] | None = None) -> int:
    ap = run_arguments(__doc__.split("\n")[0], ",".join(d.name for d in DRIVES))
    ap.add_argument("--quick", action="store_true",
                    help=f"synthetic_long on frames 0-599 only ({QUICK_LONG})")
    args = ap.parse_args(argv)
    wanted = wanted_drives(ap, args.drives)
    logging.getLogger("odofuse").setLevel(logging.WARNING)
    results: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_fusion_drives_") as tmp:
        for drive in DRIVES:
            if drive.name in wanted:
                print(f"bench_fusion_drives: running {drive.name}", file=sys.stderr, flush=True)
                results[drive.name] = run_drive(drive, args.data.resolve(),
                                                args.cache.resolve(), Path(tmp), args.extra,
                                                args.quick)
    print(report(results, args.extra, args.quick))
    if args.json is not None:
        args.json.write_text(json.dumps(jsonable(
            {"overrides": args.extra, "quick": args.quick, "drives": results}), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
