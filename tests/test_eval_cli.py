"""``odofuse-eval EST REF``: the format detected, one table of ATE/RPE/KITTI errors, the path
of ``metrics.json`` printed, figures equal to evo's, input errors in one line with exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from evo.core import metrics as evo_metrics
from evo.core import sync
from evo.tools import file_interface

from odofuse.core.geometry import make_T, so3_exp
from odofuse.core.types import Trajectory
from odofuse.eval_cli import default_out_dir, main
from odofuse.io.trajectory_files import write_kitti_poses, write_tum

REPO = Path(__file__).resolve().parents[1]


def _pair(tmp_path: Path) -> tuple[Trajectory, Trajectory]:
    """A 300 m curving reference and a drifting, noisy estimate of it (10 Hz)."""
    rng = np.random.default_rng(7)
    n = 300
    yaw = np.cumsum(np.full(n, 0.01))
    p_ref = np.cumsum(np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(n)]), axis=0)
    R = so3_exp(np.column_stack([np.zeros(n), np.zeros(n), yaw]))
    ref = Trajectory(np.arange(n) * 0.1, make_T(R, p_ref), "world", "body")
    p_est = p_ref * 1.01 + rng.normal(0.0, 0.2, (n, 3)) + [3.0, -1.0, 0.5]
    R_est = so3_exp(np.column_stack([np.zeros(n), np.zeros(n), yaw + rng.normal(0, 0.01, n)]))
    est = Trajectory(ref.t_s, make_T(R_est, p_est), "world", "body")
    write_kitti_poses(tmp_path / "ref.kitti.txt", ref.T_world_body)
    write_kitti_poses(tmp_path / "est.kitti.txt", est.T_world_body)
    write_tum(tmp_path / "ref.tum.txt", ref)
    write_tum(tmp_path / "est.tum.txt", est)
    return est, ref


def _evo_ape_rmse(est: Path, ref: Path, align: str, tum: bool) -> float:
    if tum:
        r, e = sync.associate_trajectories(file_interface.read_tum_trajectory_file(str(ref)),
                                           file_interface.read_tum_trajectory_file(str(est)))
    else:
        r = file_interface.read_kitti_poses_file(str(ref))
        e = file_interface.read_kitti_poses_file(str(est))
    if align in ("se3", "sim3"):
        e.align(r, correct_scale=align == "sim3")
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((r, e))
    return float(ape.get_statistic(evo_metrics.StatisticsType.rmse))


@pytest.mark.parametrize("fmt", ["kitti", "tum"])
@pytest.mark.parametrize("align", ["se3", "sim3", "none"])
def test_eval_prints_one_table_and_writes_metrics(
        tmp_path: Path, capsys: pytest.CaptureFixture, fmt: str, align: str) -> None:
    _pair(tmp_path)
    est, ref = tmp_path / f"est.{fmt}.txt", tmp_path / f"ref.{fmt}.txt"
    out = tmp_path / "eval"
    assert main([str(est), str(ref), "--align", align, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["format"] == fmt and doc["align"] == align
    figures = doc["models"]["estimate"]
    assert figures[f"ate_{align}_rmse_m"] == pytest.approx(
        _evo_ape_rmse(est, ref, align, fmt == "tum"), abs=1e-6)
    assert figures["n_poses"] == 300 and np.isfinite(figures["kitti_t_err_pct"])
    for key in (f"ate_{align}_rmse_m", "rpe_trans_rmse_m", "rpe_rot_rmse_deg",
                "kitti_t_err_pct", "kitti_r_err_deg_per_100m"):
        assert f"| {key} | {figures[key]:.6f} |" in printed  # one table holds them all
    assert printed.count("**Evaluation**") == 1
    assert printed.rstrip().endswith(f"metrics.json: {(out / 'metrics.json').resolve()}")


def _error_line(capsys: pytest.CaptureFixture) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_eval_input_errors_are_one_line_exit_2(tmp_path: Path,
                                               capsys: pytest.CaptureFixture) -> None:
    _pair(tmp_path)
    out = str(tmp_path / "eval")
    tum, kitti = str(tmp_path / "est.tum.txt"), str(tmp_path / "ref.kitti.txt")
    assert main([tum, str(tmp_path / "ref.tum.txt"), "--format", "kitti", "--out", out]) == 2
    line = _error_line(capsys)
    assert f"{tum}:1: a TUM file" in line and "set --format=tum" in line
    assert main([tum, kitti, "--out", out]) == 2
    assert "give both in one format" in _error_line(capsys)
    assert main([str(tmp_path / "none.txt"), kitti, "--out", out]) == 2
    assert "none.txt: cannot read trajectory file" in _error_line(capsys)
    (tmp_path / "bad.txt").write_text("1 2 3\n")
    assert main([str(tmp_path / "bad.txt"), kitti, "--out", out]) == 2
    assert "bad.txt:1: line has 3 values" in _error_line(capsys)
    assert not (tmp_path / "eval" / "metrics.json").exists()
    with pytest.raises(SystemExit) as exc:
        main([tum, kitti, "--align", "sim2"])
    assert exc.value.code == 2


def test_default_out_dir_is_new_under_output_dir(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    from datetime import datetime

    monkeypatch.setenv("ODOFUSE_OUTPUT_DIR", str(tmp_path / "o"))
    now = datetime(2026, 1, 2, 3, 4, 5)
    first = default_out_dir(now)
    assert first == tmp_path / "o" / "eval" / "2026-01-02" / "03-04-05"
    first.mkdir(parents=True)
    assert default_out_dir(now) == first.with_name("03-04-05-2")


def test_console_script_is_declared_and_runs(tmp_path: Path) -> None:
    assert 'odofuse-eval = "odofuse.eval_cli:main"' in (REPO / "pyproject.toml").read_text()
    _pair(tmp_path)
    exe = Path(sys.executable).parent / "odofuse-eval"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "odofuse.eval_cli"]
    res = subprocess.run([*cmd, "est.tum.txt", "ref.tum.txt", "--out", "e"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"metrics.json: {tmp_path / 'e' / 'metrics.json'}" in res.stdout


@pytest.mark.kitti
def test_eval_on_kitti_reference_equals_evo(kitti_root: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    est = kitti_root / "reference" / "KITTI_00_ORB.txt"
    ref = kitti_root / "odometry" / "dataset" / "poses" / "00.txt"
    assert main([str(est), str(ref), "--out", str(tmp_path)]) == 0
    figures = json.loads((tmp_path / "metrics.json").read_text())["models"]["estimate"]
    assert figures["ate_se3_rmse_m"] == pytest.approx(_evo_ape_rmse(est, ref, "se3", False),
                                                      abs=1e-6)
    assert figures["kitti_t_err_pct"] == pytest.approx(0.69973371, rel=1e-6)  # the devkit's
    assert "| kitti_t_err_pct | 0.699734 |" in capsys.readouterr().out
