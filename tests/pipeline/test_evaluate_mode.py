"""``mode=evaluate``: odofuse equals evo on the KITTI 00 reference trajectories."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from evo.core import metrics as evo_metrics
from evo.core.trajectory import PosePath3D
from evo.tools import file_interface


def _evo_ate_se3(est: Path, ref: Path) -> float:
    traj_est = file_interface.read_kitti_poses_file(str(est))
    traj_ref = file_interface.read_kitti_poses_file(str(ref))
    traj_est = PosePath3D(poses_se3=traj_est.poses_se3)
    traj_est.align(traj_ref, correct_scale=False)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((traj_ref, traj_est))
    return float(ape.get_statistic(evo_metrics.StatisticsType.rmse))


@pytest.mark.kitti
@pytest.mark.parametrize("name", ["KITTI_00_ORB.txt", "KITTI_00_SPTAM.txt"])
def test_evaluate_mode_equals_evo(kitti_root: Path, tmp_path: Path, name: str) -> None:
    est = kitti_root / "reference" / name
    ref = kitti_root / "odometry" / "dataset" / "poses" / "00.txt"
    run = tmp_path / "eval"
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "out"), "CI": "1"}
    res = subprocess.run(
        [sys.executable, "-m", "odofuse", "mode=evaluate", f"eval.estimate={est}",
         f"eval.reference={ref}", "eval.format=kitti", f"hydra.run.dir={run}"],
        env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    figures = json.loads((run / "metrics.json").read_text())["models"]["estimate"]
    assert figures["ate_se3_rmse_m"] == pytest.approx(_evo_ate_se3(est, ref), abs=1e-6)
    assert "ate_se3_rmse_m" in res.stdout
    assert np.isfinite(figures["kitti_t_err_pct"])
    assert np.isfinite(figures["kitti_r_err_deg_per_100m"])


def test_evaluate_mode_missing_file_fails(tmp_path: Path) -> None:
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "out"), "CI": "1"}
    res = subprocess.run(
        [sys.executable, "-m", "odofuse", "mode=evaluate", f"eval.estimate={tmp_path / 'no.txt'}",
         f"eval.reference={tmp_path / 'no.txt'}", f"hydra.run.dir={tmp_path / 'r'}"],
        env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode != 0 and "no.txt" in res.stderr
    assert not (tmp_path / "r" / "metrics.json").exists()


def _tum_pair(tmp_path: Path) -> tuple[Path, Path]:
    from odofuse.core.geometry import make_T, so3_exp
    from odofuse.core.types import Trajectory
    from odofuse.io.trajectory_files import write_tum

    rng = np.random.default_rng(4)
    n = 40
    p_m = np.column_stack([np.arange(n) * 1.0, np.sin(np.arange(n) / 5.0), np.zeros(n)])
    T = make_T(so3_exp(np.zeros((n, 3))), p_m)
    t_s = np.arange(n) * 0.1
    T_est = T.copy()
    T_est[:, :3, 3] += rng.normal(0.0, 0.05, (n, 3))
    write_tum(tmp_path / "ref.tum", Trajectory(t_s, T, "world", "body"))
    write_tum(tmp_path / "est.tum", Trajectory(t_s, T_est, "world", "body"))
    return tmp_path / "est.tum", tmp_path / "ref.tum"


def _evaluate(tmp_path: Path, *overrides: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "out"), "CI": "1"}
    return subprocess.run(
        [sys.executable, "-m", "odofuse", "mode=evaluate", *overrides,
         f"hydra.run.dir={tmp_path / 'r'}"],
        env=env, capture_output=True, text=True, timeout=300)


def test_evaluate_mode_detects_tum(tmp_path: Path) -> None:
    """Without eval.format the format is read from the files; the table and the path of
    metrics.json are printed."""
    est, ref = _tum_pair(tmp_path)
    res = _evaluate(tmp_path, f"eval.estimate={est}", f"eval.reference={ref}")
    assert res.returncode == 0, res.stderr[-2000:]
    doc = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert doc["format"] == "tum" and doc["models"]["estimate"]["n_poses"] == 40
    assert "| ate_se3_rmse_m |" in res.stdout and "| rpe_trans_rmse_m |" in res.stdout
    assert f"metrics.json: {tmp_path / 'r' / 'metrics.json'}" in res.stdout


def test_evaluate_mode_wrong_format_says_which_to_set(tmp_path: Path) -> None:
    est, ref = _tum_pair(tmp_path)
    res = _evaluate(tmp_path, f"eval.estimate={est}", f"eval.reference={ref}",
                    "eval.format=kitti")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert f"{est}:1: a TUM file" in lines[0] and "set eval.format=tum" in lines[0]
    assert not (tmp_path / "r" / "metrics.json").exists()
