"""evo, run on a run folder's written trajectories with the commands ``metrics.json`` names
(``info.evo``), gives every figure the run printed and recorded, to 1e-6."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from evo.cli import ape, ape_parser, rpe, rpe_parser
from evo.tools import file_interface

from odofuse.io.trajectory_files import read_tum
from odofuse.pipeline.app import run_and_write
from tests.pipeline.conftest import compose_plain

TOL = 1e-6


def _statistic(key: str) -> str:
    """The evo statistic a figure key names (``ate_max_m`` -> ``max``), else ``rmse``."""
    return next((s for s in ("mean", "median", "max") if f"_{s}_" in key), "rmse")


def _evo(command: str, tmp: Path) -> dict[str, float]:
    """Run one ``evo_ape``/``evo_rpe`` command line in-process (in the run folder); its
    statistics."""
    argv = shlex.split(command)
    app, parser = {"evo_ape": (ape, ape_parser), "evo_rpe": (rpe, rpe_parser)}[argv[0]]
    res = tmp / "res.zip"
    res.unlink(missing_ok=True)
    args = parser.parser().parse_args(
        [*argv[1:], "--save_results", str(res), "--silent", "--no_warnings"])
    app.run(args)
    return file_interface.load_res_file(str(res)).stats


def _check_every_figure(run_dir: Path, tmp: Path, monkeypatch: pytest.MonkeyPatch
                        ) -> dict[str, Any]:
    monkeypatch.chdir(run_dir)  # the commands are run in the run folder
    doc = json.loads((run_dir / "metrics.json").read_text())
    commands = doc["info"]["evo"]
    assert {"ate_rmse_m", "ate_se3_rmse_m", "ate_sim3_rmse_m", "rpe_trans_rmse_m",
            "rpe_rot_rmse_deg", "position_rms_2d_m"} <= set(commands)
    for model, figures in doc["models"].items():
        for key, command in commands.items():
            got = _evo(command.format(model=model), tmp)[_statistic(key)]
            assert got == pytest.approx(figures[key], abs=TOL), (model, key, command)
    return doc


def _evo_cli_rmse(run_dir: Path, command: str, tmp: Path) -> float:
    """The command as a user types it, in the run folder (the ``evo_ape`` script)."""
    exe = Path(sys.executable).parent / shlex.split(command)[0]
    res = tmp / "cli.zip"
    subprocess.run([str(exe), *shlex.split(command)[1:], "--save_results", str(res),
                    "--no_warnings"], cwd=run_dir, check=True, capture_output=True,
                   timeout=120)
    return float(file_interface.load_res_file(str(res)).stats["rmse"])


@pytest.mark.kitti
def test_evo_reproduces_kitti06_with_raw(kitti_root: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """KITTI 06 frames 0-50 with raw data: frames 0-11 have made-up truth and are not
    scored; the relative models are written anchored where they are scored (frame 12)."""
    plain = compose_plain(tmp_path / "out", [
        "dataset=kitti_odometry", f"dataset.root={kitti_root / 'odometry'}",
        "dataset.sequence=06", f"dataset.raw_root={kitti_root / 'raw'}", "dataset.last=50",
        "sensors=vision_imu"])
    run = tmp_path / "run"
    run_and_write(plain, run)
    doc = _check_every_figure(run, tmp_path, monkeypatch)
    gt = read_tum(run / "trajectories" / "ground_truth.tum.txt")
    vision = read_tum(run / "trajectories" / "vision.tum.txt")
    assert len(gt) == 39 and len(vision) == 51  # the truth of frames 12-50 only
    np.testing.assert_allclose(vision.p_world_m[12], gt.p_world_m[0], atol=1e-9)
    cli = _evo_cli_rmse(run, doc["info"]["evo"]["ate_rmse_m"].format(model="vision"), tmp_path)
    assert cli == pytest.approx(doc["models"]["vision"]["ate_rmse_m"], abs=TOL)


@pytest.mark.kitti
def test_evo_reproduces_raw_drive_imu_gps(kitti_root: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Raw drive 2011_09_30_drive_0020, IMU+GPS, in the level (ENU) frame."""
    plain = compose_plain(tmp_path / "out", [
        "dataset=kitti_raw", f"dataset.root={kitti_root / 'raw'}", "dataset.date=2011_09_30",
        "dataset.drive=0020", "sensors=imu_gps", "gps.sigma_m=1.5"])
    run = tmp_path / "run"
    run_and_write(plain, run)
    doc = _check_every_figure(run, tmp_path, monkeypatch)
    assert "--project_to_plane xy" in doc["info"]["evo"]["ate_rmse_2d_m"]  # z up
    cli = _evo_cli_rmse(run, doc["info"]["evo"]["ate_rmse_m"].format(model="imu_gps"),
                        tmp_path)
    assert cli == pytest.approx(doc["models"]["imu_gps"]["ate_rmse_m"], abs=TOL)


def test_evo_reproduces_synthetic(shared_cache: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The synthetic drive with every sensor (cam0-first frame, y down)."""
    run = tmp_path / "run"
    run_and_write(compose_plain(shared_cache), run)
    doc = _check_every_figure(run, tmp_path, monkeypatch)
    assert "--project_to_plane xz" in doc["info"]["evo"]["ate_rmse_2d_m"]
    assert len(doc["models"]) == 7
