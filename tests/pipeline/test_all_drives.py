"""IMU+GPS and IMU alone on every shared KITTI raw OXTS drive, through the pipeline.

IMU+GPS (``sensors=imu_gps gps.sigma_m=1.5 seed=0``, default ``fusion=joint``, the
same settings everywhere) has a 2-D RMSE at most half of GPS alone's on every drive, and a
median near the measured one. On drive 0039 (starts at 7 m/s) IMU alone, initialised
by in-motion alignment, stays within a few metres and never reverses.
``python benchmarks/bench_drives.py`` prints the same figures as a table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.pipeline.app import execute
from tests.pipeline.conftest import compose_plain

pytestmark = pytest.mark.kitti

# measured with benchmarks/bench_drives.py: median 0.302 m, worst ratio 0.245
MEDIAN_BOUND_M = 0.37  # ~1.25 x measured
RATIO_BOUND = 0.5  # at most half of GPS alone's error, per drive
WORST_RATIO_BOUND = 0.31  # ~1.25 x measured
# IMU alone on 0039 (measured): 15.85 m from the first 5 s of fixes (imu.align_window_s),
# 0.753 m from a 15 s alignment
IMU_0039_BOUND_M = 19.8
IMU_0039_15S_BOUND_M = 0.95


def _drives(raw: Path) -> list[tuple[str, str]]:
    out = []
    for date_dir in sorted(p for p in raw.iterdir() if p.is_dir()):
        for d in sorted(date_dir.glob(f"{date_dir.name}_drive_*_sync")):
            if (d / "oxts" / "data").is_dir():
                out.append((date_dir.name, d.name.split("_drive_")[1][:4]))
    return out


def _run(out_dir: str, raw: str, date: str, drive: str, sensors: str, *extra: str) -> dict:
    plain = compose_plain(Path(out_dir), [
        "dataset=kitti_raw", f"dataset.root={raw}", f"dataset.date={date}",
        f"dataset.drive={drive}", f"sensors={sensors}", "gps.sigma_m=1.5", "seed=0", *extra])
    arts, _ = execute(plain, ("metrics",))
    return arts["metrics"]


def _ratios(out_dir: str, raw: str, date: str, drive: str) -> tuple[str, float, float]:
    models = _run(out_dir, raw, date, drive, "imu_gps")["models"]
    fused, gps = models["imu_gps"]["ate_rmse_2d_m"], models["gps"]["ate_rmse_2d_m"]
    return f"{date}_{drive}", fused, fused / gps


def test_imu_gps_at_most_half_of_gps_on_every_drive(kitti_root: Path,
                                                   tmp_path_factory) -> None:
    from joblib import Parallel, delayed

    raw = kitti_root / "raw"
    drives = _drives(raw)
    assert len(drives) >= 99
    out = str(tmp_path_factory.mktemp("all_drives"))
    rows = Parallel(n_jobs=2)(delayed(_ratios)(out, str(raw), date, drive)
                              for date, drive in drives)
    worst = max(rows, key=lambda r: r[2])
    over = [r for r in rows if r[2] > RATIO_BOUND]
    assert not over, f"IMU+GPS above {RATIO_BOUND} x GPS alone: {over}"
    assert worst[2] <= WORST_RATIO_BOUND, worst
    median = float(np.median([r[1] for r in rows]))
    assert median <= MEDIAN_BOUND_M, (median, worst)


def test_imu_alone_on_drive_0039_starts_in_motion(kitti_root: Path, tmp_path: Path) -> None:
    """0039 starts in motion: the in-motion alignment gives IMU alone its start. From the
    default 5 s of fixes its roll and pitch are up to 1.9 deg from the 15 s fit's, and the
    dead reckoning drifts to 15.9 m; from 15 s it holds to 0.75 m."""
    metrics = _run(str(tmp_path), str(kitti_root / "raw"), "2011_09_26", "0039", "imu")
    assert metrics["models"]["imu"]["ate_rmse_m"] <= IMU_0039_BOUND_M
    assert metrics["models"]["imu"]["init_gps_s"] <= 5.0
    metrics = _run(str(tmp_path), str(kitti_root / "raw"), "2011_09_26", "0039", "imu",
                   "imu.align_window_s=15")
    imu = metrics["models"]["imu"]
    assert imu["ate_rmse_m"] <= IMU_0039_15S_BOUND_M
    est = metrics["trajectories"]["imu"].p_world_m
    ref = metrics["ground_truth"].p_world_m
    assert len(est) == len(ref) == 160
    d_ref = np.diff(ref, axis=0)
    along = np.sum(np.diff(est, axis=0) * d_ref, axis=1) / np.linalg.norm(d_ref, axis=1)
    assert along.min() > 0.0  # the along-track velocity never reverses (was -0.9 m/s)
