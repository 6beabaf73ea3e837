"""The command line when something is wrong: one line and exit 2 for an input error, one
line and exit 130 for Ctrl-C, no leftover run folder, and sweeps that survive a bad job."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from tests.pipeline.conftest import TINY

REPO = Path(__file__).resolve().parents[2]


def _cli(args: list[str], cwd: Path, out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(out), "CI": "1"}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run([sys.executable, "-m", "odofuse", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def _failed_run(tmp_path: Path) -> Path:
    run = tmp_path / "failed_run"
    (run / ".hydra").mkdir(parents=True)
    (run / "failed.json").write_text(json.dumps({"status": "failed", "kind": "input",
                                                 "exit_code": 2, "error": "no drive"}))
    return run


@pytest.mark.parametrize(("args", "expected"), [
    (["vo.detectr=orb"], "Could not override 'vo.detectr'"),
    (["sensors=lidar"], "Available options in 'sensors': gps, imu, imu_gps"),
    (["dataset=kitti_raw"], "dataset.root: unset; dataset=kitti_raw needs the folder"),
    (["dataset=kitti_odometry", "dataset.root=", "sensors=vision"],
     "dataset.root: empty; dataset=kitti_odometry needs the folder"),
    (["dataset=kitti_raw", "dataset.root=NOWHERE", "dataset.drive=2011_09_26/0001"],
     "dataset.root: NOWHERE does not exist"),
    (["mode=report", "report.run_dir=conf"],
     "report.run_dir: conf is not a run or sweep folder (a run holds config.yaml, steps.json, "
     "metrics.json"),
    (["mode=report", "report.run_dir=FAILED"], "report.run_dir: FAILED is a failed run "
                                               "(no drive): nothing to rebuild"),
    (["mode=fly"], "mode: unknown mode 'fly'; use run, report, evaluate or cache"),
])
def test_input_error_is_one_line_exit_2_and_leaves_no_run_folder(
        tmp_path: Path, args: list[str], expected: str) -> None:
    failed = _failed_run(tmp_path)
    nowhere = tmp_path / "nowhere"
    args = [a.replace("NOWHERE", str(nowhere)).replace("FAILED", str(failed)) for a in args]
    expected = expected.replace("NOWHERE", str(nowhere)).replace("FAILED", str(failed))
    run = tmp_path / "runs" / "day" / "time"
    res = _cli([*args, f"hydra.run.dir={run}"], REPO, tmp_path / "out")
    assert res.returncode == 2, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("odofuse: ERROR: "), res.stderr[-2000:]
    assert expected in lines[0]
    assert res.stdout == ""
    assert not run.exists() and not run.parent.exists()


def test_a_sweep_whose_override_does_not_compose_leaves_no_sweep_folder(tmp_path: Path) -> None:
    sweep = tmp_path / "multirun" / "day" / "time"
    res = _cli(["-m", "sensors=imu,lidar", f"hydra.sweep.dir={sweep}"], tmp_path,
               tmp_path / "out")
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "odofuse: ERROR: In 'config': Could not find 'sensors/lidar'; Available options in "
        "'sensors': gps, imu, imu_gps, imu_gps_speed, vision, vision_gps, vision_imu, "
        "vision_imu_gps, vision_imu_gps_speed"]
    assert not sweep.exists() and not sweep.parent.exists()


def test_a_bad_setting_of_a_sweep_job_is_recorded_and_the_others_finish(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    res = _cli(["-m", *TINY, "dataset.synthetic.route.n_frames=40", "sensors=imu_gps",
                "fusion.particles=0,200", f"hydra.sweep.dir={sweep}"], tmp_path,
               tmp_path / "out")
    assert res.returncode == 2, res.stderr[-3000:]
    assert "Traceback" not in res.stderr
    assert (sweep / "1" / "metrics.json").is_file()
    failure = json.loads((sweep / "0" / "failed.json").read_text())
    assert failure == {"status": "failed", "kind": "input", "exit_code": 2,
                       "error": "fusion.particles: must be >= 1, got 0"}
    assert res.stderr.strip().splitlines()[-2:] == [
        "odofuse: ERROR: job 0 failed: fusion.particles: must be >= 1, got 0",
        f"odofuse: ERROR: 1 of 2 jobs failed; the others finished (summary in {sweep})"]
    table = pd.read_csv(sweep / "summary.csv")
    bad = table[table["status"] == "failed"]
    assert list(bad["job"]) == [0] and list(bad["error"]) == [failure["error"]]
    assert set(table.loc[table["status"] == "ok", "model"]) >= {"imu_gps", "gps", "imu"}
    assert f"fusion.particles=0): {failure['error']}" in (sweep / "summary.md").read_text()
    # mode=report rebuilds the job that ran and keeps the failed one's row
    (sweep / "summary.csv").unlink()
    res = _cli(["mode=report", f"report.run_dir={sweep}", f"hydra.run.dir={tmp_path / 'r'}"],
               tmp_path, tmp_path / "out")
    assert res.returncode == 0, res.stderr[-3000:]
    assert "failed" in set(pd.read_csv(sweep / "summary.csv")["status"])


def test_ctrl_c_is_one_line_exit_130_and_the_run_folder_says_so(tmp_path: Path) -> None:
    """Ctrl-C while a step computes (SIGINT to the process group, as a terminal sends it):
    no traceback, exit 130; the folder of a run that had computed something is kept, marked
    failed, and ``mode=report`` refuses it."""
    run = tmp_path / "run"
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "out"), "CI": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "odofuse", *TINY, "dataset.synthetic.route.n_frames=200", "vo=sift",
         "runtime.threads=1", f"hydra.run.dir={run}"], cwd=tmp_path, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        # as from a terminal: a suite started in the background (``cmd &``) ignores SIGINT,
        # and a child would inherit that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen = []
    deadline = time.time() + 300
    for line in proc.stderr:
        seen.append(line)
        if "running step vo" in line or time.time() > deadline:
            break
    time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGINT)
    _, rest = proc.communicate(timeout=60)
    err = "".join(seen) + rest
    assert proc.returncode == 130, err[-3000:]
    assert "Traceback" not in err
    assert [ln for ln in err.splitlines() if "ERROR" in ln] == [
        f"odofuse: ERROR: interrupted (run folder {run})"]
    assert json.loads((run / "failed.json").read_text())["kind"] == "interrupted"
    assert not (run / "metrics.json").exists()
    res = _cli(["mode=report", f"report.run_dir={run}", f"hydra.run.dir={tmp_path / 'r'}"],
               tmp_path, tmp_path / "out")
    assert res.returncode == 2 and "is a failed run (interrupted (Ctrl-C))" in res.stderr


def test_a_bug_exits_1_with_its_traceback_and_leaves_no_run_folder(tmp_path: Path) -> None:
    run = tmp_path / "run"
    code = ("import sys\nimport odofuse.pipeline.app as app\n"
            "def boom(cfg, job_dir, on_call):\n    raise ValueError('a bug')\n"
            "app._task = boom\n"
            f"sys.argv = ['odofuse', 'hydra.run.dir={run}']\n"
            "from odofuse.__main__ import main\nmain()\n")
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 1
    assert "Traceback" in res.stderr and res.stderr.strip().endswith("ValueError: a bug")
    assert not run.exists()
