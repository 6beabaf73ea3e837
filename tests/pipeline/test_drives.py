"""``odofuse-drives``: one job per drive under a root, and the per-drive summary."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from odofuse.data.loaders import list_odometry_sequences, list_raw_drives
from odofuse.drives import drive_overrides
from odofuse.errors import ConfigError
from odofuse.pipeline.app import execute
from odofuse.report.sweep_report import drive_table
from tests.pipeline.conftest import compose_plain

DATE = "2030_01_01"


@pytest.fixture(scope="module")
def two_drives(shared_cache: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A raw root holding the tiny synthetic drive twice (drives 0001 and 0002)."""
    results, _ = execute(compose_plain(shared_cache, ["sensors=imu_gps"]), wanted=("dataset",))
    src = Path(results["dataset"].source)
    root = tmp_path_factory.mktemp("raw")
    shutil.copytree(src / DATE, root / DATE)
    shutil.copytree(root / DATE / f"{DATE}_drive_0001_sync",
                    root / DATE / f"{DATE}_drive_0002_sync")
    (root / "2030_01_02" / "2030_01_02_drive_0009_sync").mkdir(parents=True)  # no oxts/
    return root


def test_list_drives(two_drives: Path, tmp_path: Path) -> None:
    assert list_raw_drives(two_drives) == [f"{DATE}/0001", f"{DATE}/0002"]
    assert list_raw_drives(tmp_path) == []
    (tmp_path / "dataset" / "sequences" / "03" / "image_0").mkdir(parents=True)
    (tmp_path / "dataset" / "sequences" / "03" / "image_1").mkdir()
    (tmp_path / "dataset" / "sequences" / "04").mkdir()
    assert list_odometry_sequences(tmp_path) == ["03"]


def test_drive_overrides_and_errors(two_drives: Path, tmp_path: Path) -> None:
    args = drive_overrides([f"dataset.root={two_drives}", "sensors=imu_gps"])
    assert args[0] == "-m" and args[-1] == f"dataset.drive={DATE}/0001,{DATE}/0002"
    assert "dataset=kitti_raw" in args
    with pytest.raises(ConfigError, match="no kitti_raw drive"):
        drive_overrides([f"dataset.root={tmp_path}"])
    with pytest.raises(ConfigError, match="dataset.root"):
        drive_overrides(["dataset=kitti_raw"])
    with pytest.raises(ConfigError, match="dataset.drive"):
        drive_overrides([f"dataset.root={two_drives}", "dataset.drive=0001"])
    with pytest.raises(ConfigError, match="synthetic"):
        drive_overrides(["dataset=synthetic"])


def test_drives_cli_runs_every_drive_and_writes_the_summary(two_drives: Path,
                                                           tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "out"), "CI": "1"}
    res = subprocess.run(
        [sys.executable, "-m", "odofuse.drives", f"dataset.root={two_drives}",
         "sensors=imu_gps", "gps.sigma_m=1.5", "runtime.progress=false",
         f"hydra.sweep.dir={sweep}"], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert len(list(sweep.glob("*/metrics.json"))) == 2
    table = pd.read_csv(sweep / "drives.csv", index_col=0)
    assert list(table.index) == [f"{DATE}/0001", f"{DATE}/0002", "median", "worst",
                                 "worse than gps"]
    assert {"gps", "imu", "imu_gps", "imu_gps/gps"} <= set(table.columns)
    ratio = table.loc[[f"{DATE}/0001", f"{DATE}/0002"], "imu_gps/gps"]
    assert table.at["worst", "imu_gps/gps"] == pytest.approx(ratio.max())
    assert table.at["worse than gps", "imu_gps"] == float((ratio > 1).sum())
    assert "median" in (sweep / "drives.md").read_text()
    # the summary shows the drive, not the constant overrides, as its column and labels
    md = (sweep / "summary.md").read_text()
    header = next(ln for ln in md.splitlines() if ln.startswith("| job"))
    assert "dataset.drive" in header and "gps.sigma_m" not in header
    assert "Same in every job:" in md and "`gps.sigma_m=1.5`" in md


def test_drive_table_aggregates() -> None:
    rows = []
    for drive, (g, f) in {"a": (2.0, 0.5), "b": (2.0, 3.0), "c": (1.0, 0.2)}.items():
        rows += [{"job": drive, "dataset.drive": drive, "gps.sigma_m": "1.5", "model": "gps",
                  "position_rms_2d_m": g},
                 {"job": drive, "dataset.drive": drive, "gps.sigma_m": "1.5",
                  "model": "imu_gps", "position_rms_2d_m": f}]
    t = drive_table(pd.DataFrame(rows))
    assert list(t.columns) == ["gps", "imu_gps", "imu_gps/gps"]
    assert t.at["median", "imu_gps"] == 0.5 and t.at["worst", "imu_gps/gps"] == 1.5
    assert t.at["worse than gps", "imu_gps"] == 1.0
    assert t.at["worse than gps", "imu_gps/gps"] == 1.0
    assert drive_table(pd.DataFrame(rows).drop(columns="dataset.drive")) is None


def test_drive_table_with_another_swept_key_has_a_block_per_setting() -> None:
    rows = []
    for est, f in (("joint", 0.5), ("ekf", 3.0)):
        for drive in ("a", "b"):
            rows += [{"job": drive + est, "dataset.drive": drive, "fusion": est,
                      "model": "gps", "position_rms_2d_m": 2.0},
                     {"job": drive + est, "dataset.drive": drive, "fusion": est,
                      "model": "imu_gps", "position_rms_2d_m": f}]
    t = drive_table(pd.DataFrame(rows))
    assert list(t["setting"].unique()) == ["fusion=joint", "fusion=ekf"]
    ekf = t[t["setting"] == "fusion=ekf"]
    assert ekf.at["worse than gps", "imu_gps"] == 2.0
    assert t[t["setting"] == "fusion=joint"].at["median", "imu_gps"] == 0.5


def test_drives_survive_a_bad_drive(two_drives: Path, tmp_path: Path) -> None:
    """A drive with a truncated OXTS record fails alone: the other drives run, its row in
    summary.csv, drives.md and the page says why in one line, and the command exits 2."""
    root = tmp_path / "raw"
    shutil.copytree(two_drives, root)
    bad = root / DATE / f"{DATE}_drive_0003_sync"
    shutil.copytree(root / DATE / f"{DATE}_drive_0001_sync", bad)
    rec = bad / "oxts" / "data" / "0000000020.txt"
    rec.write_text(" ".join(rec.read_text().split()[:12]))
    sweep = tmp_path / "sweep"
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "out"), "CI": "1"}
    res = subprocess.run(
        [sys.executable, "-m", "odofuse.drives", f"dataset.root={root}", "sensors=imu_gps",
         "runtime.progress=false", f"hydra.sweep.dir={sweep}"], cwd=tmp_path, env=env,
        capture_output=True, text=True, timeout=600)
    assert res.returncode == 2, res.stderr[-3000:]
    assert "Traceback" not in res.stderr
    reason = f"{rec}:1: expected 30 values, got 12"
    assert f"odofuse: ERROR: job 2 failed: {reason}" in res.stderr.splitlines()
    assert len(list(sweep.glob("*/metrics.json"))) == 2
    summary = pd.read_csv(sweep / "summary.csv")
    failed = summary[summary["status"] == "failed"]
    assert list(failed["dataset.drive"]) == [f"{DATE}/0003"]
    assert list(failed["error"]) == [reason]
    drives = pd.read_csv(sweep / "drives.csv", index_col=0)
    assert drives.at[f"{DATE}/0003", "error"] == reason
    assert drives.loc[[f"{DATE}/0001", f"{DATE}/0002"], "imu_gps"].notna().all()
    md_rows = [ln for ln in (sweep / "drives.md").read_text().splitlines()
               if ln.startswith(f"| {DATE}/0003")]
    assert len(md_rows) == 1 and reason in md_rows[0]
    page = (sweep / "summary.md").read_text()
    assert any(reason in ln and "0003" in ln for ln in page.splitlines())


@pytest.mark.parametrize(("args", "expected"), [
    (["dataset.root=ROOT"], "odofuse-drives: error: dataset.root: no kitti_raw drive under "
                            "ROOT (looked for <date>/<date>_drive_<drive>_sync/oxts); ROOT "
                            "holds: notes.txt"),
    (["dataset.root=ROOT", "sensors=lidar"], "odofuse-drives: error: In 'config': Could not "
                                             "find 'sensors/lidar'; Available options in "
                                             "'sensors': gps, imu"),
])
def test_drives_input_error_is_one_line(tmp_path: Path, args: list[str],
                                        expected: str) -> None:
    (tmp_path / "notes.txt").write_text("")
    res = subprocess.run([sys.executable, "-m", "odofuse.drives",
                          *[a.replace("ROOT", str(tmp_path)) for a in args]],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(expected.replace("ROOT", str(tmp_path)))
