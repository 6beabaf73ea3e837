"""IMU+GPS against GPS alone on every KITTI raw drive with OXTS under a root.

For each ``<root>/<date>/<date>_drive_<drive>_sync/oxts`` it runs the library pipeline
in-process (``sensors=imu_gps gps.sigma_m=1.5 seed=0``, default estimator ``fusion=joint``,
the same settings for every drive) up to the ``metrics`` step and prints a table:

    drive | records | GPS 2-D RMSE | IMU+GPS 2-D RMSE | ratio | worst truth pos_accuracy

with the 2-D RMSE of ``metrics.json`` (``ate_rmse_2d_m``: horizontal error, no alignment;
GPS-aided models are absolute), and the aggregate rows: median IMU+GPS RMSE, median and
worst ratio, the number of drives whose ratio exceeds 0.5. ``pos_accuracy`` is the OXTS's
own position accuracy (m); a large value means the "ground truth" itself is poor there.

The last line is the filter's GPS innovation log-likelihood summed over the drives
(``info["gps_loglik"]`` of ``run_joint``): it uses no ground truth, so comparing it across
``--extra`` settings calibrates a noise figure from the sensor data alone (the default
``fusion.joint.motion.pos_rw_m_per_sqrt_s`` is its maximum).

``ideal`` is what no GPS-aided estimator beats on average: one that knows the relative
motion exactly and estimates only the constant offset, the mean of the same drawn GPS
errors (its 2-D RMSE is the length of that mean; its expectation ``sqrt(2/n) sigma`` for
``n`` white fixes). ``vs ideal`` is IMU+GPS over it: near 1 the fused error is what the
drawn noise leaves, not the estimator.

    python benchmarks/bench_drives.py                      # ../shared/data/kitti/raw
    python benchmarks/bench_drives.py --root R --jobs 2 --only 2011_09_26
    python benchmarks/bench_drives.py --extra imu.level_window_s=3   # same override everywhere

Every run gets a fresh cache folder unless ``--cache-dir`` is given (the step keys follow
the code, so a shared cache recomputes what an edit changed). The same sweep through the
CLI, with the per-drive summary ``drives.md``:
``odofuse-drives dataset.root=../shared/data/kitti/raw sensors=imu_gps gps.sigma_m=1.5``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def find_drives(root: Path) -> list[tuple[str, str]]:
    """(date, drive) of every raw drive with OXTS under ``root`` (``list_raw_drives``)."""
    from odofuse.data.loaders import list_raw_drives

    return [tuple(d.split("/")) for d in list_raw_drives(root)]


def oxts_records(root: Path, date: str, drive: str) -> int:
    """How many OXTS record files the drive has (``<date>_drive_<drive>_sync/oxts/data``)."""
    return len(list((root / date / f"{date}_drive_{drive}_sync" / "oxts" / "data").iterdir()))


def compose(root: Path, date: str, drive: str, cache_dir: Path, out_dir: Path,
            extra: list[str]) -> dict:
    """The resolved plain config of one drive's IMU+GPS run."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    from odofuse.__main__ import CONF_DIR
    from odofuse.pipeline.config import register_configs

    register_configs()
    overrides = [
        "dataset=kitti_raw", f"dataset.root={root}", f"dataset.date={date}",
        f"dataset.drive={drive}", "sensors=imu_gps", "gps.sigma_m=1.5", "seed=0",
        f"paths.output_dir={out_dir}", f"paths.cache_dir={cache_dir}",
        "runtime.progress=false", *extra]
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        cfg = hydra_compose("config", overrides=overrides)
    return OmegaConf.to_container(cfg, resolve=True)


def worst_pos_accuracy_m(root: Path, date: str, drive: str) -> float:
    """Largest OXTS ``pos_accuracy`` (m) of the drive's real (not filled-in) records."""
    from odofuse.io.kitti import OXTS_FIELDS, read_oxts

    rec = read_oxts(Path(root) / date / f"{date}_drive_{drive}_sync" / "oxts")
    acc = rec[:, OXTS_FIELDS.index("pos_accuracy")]
    real = rec[:, OXTS_FIELDS.index("posmode")] >= 0
    return float(acc[real].max()) if real.any() else float("nan")


def ideal_offset_rmse_2d_m(truth, noisy) -> float:
    """2-D RMSE of the offset-only estimator: the truth shifted by the mean fix error.

    Parameters
    ----------
    truth, noisy : ``GpsFixes`` of the dataset (truth) and of the gps step (the drawn fixes,
        a subset of the truth's times), level frame (m).
    """
    i = np.clip(np.searchsorted(truth.t_s, noisy.t_s), 0, len(truth.t_s) - 1)
    if not np.allclose(truth.t_s[i], noisy.t_s, rtol=0.0, atol=1e-6):
        raise ValueError("ideal_offset_rmse_2d_m: fixes stamped where the truth has none")
    err = noisy.p_enu_m[:, :2] - truth.p_enu_m[i, :2]
    return float(np.linalg.norm(err.mean(axis=0)))


def run_drive(root: Path, date: str, drive: str, cache_dir: Path, out_dir: Path,
              extra: list[str]) -> dict:
    """One drive's row: records, both 2-D RMSEs, their ratio, worst truth pos_accuracy."""
    import logging

    logging.getLogger("odofuse").setLevel(logging.WARNING)
    from odofuse.pipeline.app import execute

    t0 = time.perf_counter()
    plain = compose(root, date, drive, cache_dir, out_dir, extra)
    arts, _ = execute(plain, ("metrics",))
    models = arts["metrics"]["models"]
    gps = models["gps"]["ate_rmse_2d_m"]
    fused = models["imu_gps"]["ate_rmse_2d_m"]
    return {"ideal_m": ideal_offset_rmse_2d_m(arts["dataset"].require_gps(), arts["gps"].fixes),
            "drive": f"{date}_{drive}", "records": len(arts["dataset"].t_s),
            "gps_m": gps, "imu_gps_m": fused, "ratio": fused / gps,
            "imu_m": models.get("imu", {}).get("ate_rmse_2d_m", float("nan")),
            "pos_acc_m": worst_pos_accuracy_m(root, date, drive),
            "rejected": models["imu_gps"].get("gps_rejected", float("nan")),
            "coverage_causal": _num(models.get("imu_gps.causal", {}).get("pos_3sigma_coverage")),
            "nees_causal": _num(models.get("imu_gps.causal", {}).get("nees_pos_mean")),
            "loglik": float(arts["fusion"]["imu_gps"].info.get("gps_loglik", float("nan"))),
            "seconds": time.perf_counter() - t0}


def _num(x: float | None) -> float:
    """A metrics.json figure, NaN where it is null."""
    return float("nan") if x is None else float(x)


def summarise(rows: list[dict], limit: float = 0.5) -> dict:
    """Aggregates: median fused RMSE, median/worst ratio, count of ratios above ``limit``."""
    ratio = np.array([r["ratio"] for r in rows])
    fused = np.array([r["imu_gps_m"] for r in rows])
    worst = int(np.argmax(ratio))
    cov = np.array([r.get("coverage_causal", np.nan) for r in rows])
    n_rec = np.array([r["records"] for r in rows], float)
    has = np.isfinite(cov)
    return {"n": len(rows), "median_imu_gps_m": float(np.median(fused)),
            "median_gps_m": float(np.median([r["gps_m"] for r in rows])),
            "median_ratio": float(np.median(ratio)),
            "median_ideal_m": float(np.median([r["ideal_m"] for r in rows])),
            "median_vs_ideal": float(np.median([r["imu_gps_m"] / r["ideal_m"] for r in rows])),
            "worst_ratio": float(ratio[worst]),
            "worst_drive": rows[worst]["drive"], "over_limit": int(np.sum(ratio > limit)),
            "coverage_causal_pooled": float(np.sum(cov[has] * n_rec[has]) / np.sum(n_rec[has]))
            if has.any() else float("nan"),
            "coverage_causal_in_band": int(np.sum((cov >= 0.95) & (cov <= 0.999))),
            "coverage_causal_below": int(np.sum(cov < 0.95)),
            "limit": limit, "loglik": float(sum(r.get("loglik", float("nan")) for r in rows))}


def print_table(rows: list[dict], agg: dict) -> None:
    print("| drive | records | GPS 2-D RMSE m | IMU+GPS 2-D RMSE m | ratio | IMU alone m "
          "| GPS rejected | worst truth pos_accuracy m | ideal m | vs ideal |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        flag = " **>0.5**" if r["ratio"] > agg["limit"] else ""
        print(f"| {r['drive']} | {r['records']} | {r['gps_m']:.3f} | {r['imu_gps_m']:.3f} | "
              f"{r['ratio']:.3f}{flag} | {r['imu_m']:.2f} | {r['rejected']:.0f} | "
              f"{r['pos_acc_m']:.2f} | {r['ideal_m']:.3f} | {r['imu_gps_m'] / r['ideal_m']:.2f} |")
    print(f"| **median** ({agg['n']} drives) | | {agg['median_gps_m']:.3f} | "
          f"{agg['median_imu_gps_m']:.3f} | {agg['median_ratio']:.3f} | | | | "
          f"{agg['median_ideal_m']:.3f} | {agg['median_vs_ideal']:.2f} |")
    print(f"| **worst ratio** | {agg['worst_drive']} | | | {agg['worst_ratio']:.3f} | | | | | |")
    print(f"| **drives with ratio > {agg['limit']}** | {agg['over_limit']} | | | | | | | | |")
    print(f"\nCausal IMU+GPS 3-sigma coverage (NEES <= 9), weighted by records over the "
          f"drives: {agg['coverage_causal_pooled']:.3f}; per drive: "
          f"{agg['coverage_causal_in_band']} in [0.95, 0.999], "
          f"{agg['coverage_causal_below']} below, the rest above")
    print(f"\nGPS innovation log-likelihood of the IMU+GPS filter, summed over the drives: "
          f"{agg['loglik']:.1f} (no ground truth in it: compare settings by it)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=REPO.parent / "shared/data/kitti/raw")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cache-dir", type=Path, default=None)
    ap.add_argument("--only", default="", help="substring a drive's date_drive must contain")
    ap.add_argument("--extra", action="append", default=[], help="Hydra override, repeatable")
    ap.add_argument("--json", type=Path, default=None,
                    help="also write the aggregate figures there (benchmarks/headline.py)")
    args = ap.parse_args(argv)
    from joblib import Parallel, delayed

    drives = [d for d in find_drives(args.root) if args.only in f"{d[0]}_{d[1]}"]
    with tempfile.TemporaryDirectory(prefix="bench_drives_") as tmp:
        cache = args.cache_dir or Path(tmp) / "cache"
        t0 = time.perf_counter()
        # longest drives first: better load balance over the workers
        order = sorted(drives, key=lambda d: -oxts_records(args.root, *d))
        rows = Parallel(n_jobs=args.jobs)(
            delayed(run_drive)(args.root, date, drive, cache, Path(tmp), args.extra)
            for date, drive in order)
    rows.sort(key=lambda r: r["drive"])
    agg = summarise(rows)
    print_table(rows, agg)
    if args.json is not None:
        args.json.write_text(json.dumps(agg, indent=1) + "\n")
    print(f"\n{len(rows)} drives in {time.perf_counter() - t0:.1f} s "
          f"({args.jobs} jobs); overrides: {' '.join(args.extra) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
