"""End-to-end pipeline: presets, experiments, the cache contract, the run-folder contract."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from odofuse.__main__ import CONF_DIR
from odofuse.io.trajectory_files import read_kitti_poses, read_tum
from odofuse.pipeline.app import rebuild_report, run_and_write
from tests.pipeline.conftest import TINY, compose_plain

REPO = Path(__file__).resolve().parents[2]
SENSOR_PRESETS = sorted(p.stem for p in (CONF_DIR / "sensors").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))


@pytest.mark.parametrize("preset", SENSOR_PRESETS)
def test_every_sensor_preset_runs(preset: str, shared_cache: Path, tmp_path: Path, counter) -> None:
    calls, on_call = counter
    plain = compose_plain(shared_cache, [f"sensors={preset}"])
    run_and_write(plain, tmp_path, on_call=on_call)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    use = plain["sensors"]["use"]
    for sensor in (s for s in use if s != "speed"):  # speed makes no model of its own
        assert sensor in doc["models"], sensor
        assert np.isfinite(doc["models"][sensor]["ate_rmse_m"])
    if len(use) > 1:
        assert preset in doc["models"]
    if "vision" not in use:
        assert calls["vo"] == 0, "a vision-free sensor set must not run vo"
        steps = {r["step"] for r in json.loads((tmp_path / "steps.json").read_text())}
        assert not steps & {"depth", "vo"}


@pytest.mark.parametrize("experiment", [e for e in EXPERIMENTS])
def test_every_experiment_composes_and_runs(experiment: str, shared_cache: Path,
                                            tmp_path: Path) -> None:
    plain = compose_plain(shared_cache, [f"experiment={experiment}"])
    assert plain["experiment"]["name"] == experiment
    run_and_write(plain, tmp_path)
    assert (tmp_path / "metrics.json").is_file()


def test_second_run_executes_nothing_and_changes_rerun_only_dependants(
        tmp_path: Path, counter) -> None:
    calls, on_call = counter
    out = tmp_path / "out"
    run_and_write(compose_plain(out), tmp_path / "r1", on_call=on_call)
    assert {"vo", "gps", "imu", "calibration", "fusion", "metrics", "report"} <= set(calls)
    calls.clear()
    run_and_write(compose_plain(out), tmp_path / "r2", on_call=on_call)
    assert sum(calls.values()) == 0
    steps = json.loads((tmp_path / "r2" / "steps.json").read_text())
    assert {r["cache"] for r in steps if r["step"] not in ("dataset", "depth")} == {"hit"}
    calls.clear()
    run_and_write(compose_plain(out, ["fusion.joint.gps.gate_prob=0.999"]), tmp_path / "r3",
                  on_call=on_call)
    assert set(calls) == {"fusion", "metrics", "report"}
    calls.clear()
    run_and_write(compose_plain(out, ["vo.pnp.reprojection_error_px=1.5"]), tmp_path / "r4",
                  on_call=on_call)
    assert "vo" in calls and "imu" not in calls and "gps" not in calls
    assert {"calibration", "fusion", "metrics", "report"} <= set(calls)


def test_run_folder_contract(shared_cache: Path, tmp_path: Path) -> None:
    plain = compose_plain(shared_cache)
    run_and_write(plain, tmp_path)
    for name in ("config.yaml", "steps.json", "metrics.json", "report.md", "report.html"):
        assert (tmp_path / name).is_file(), name
    steps = json.loads((tmp_path / "steps.json").read_text())
    assert [r["step"] for r in steps][-1] == "report"
    assert all({"step", "key", "cache", "seconds"} <= set(r) for r in steps)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert set(doc["models"]) == {"vision", "imu", "gps", "vision_imu", "vision_imu_gps",
                                  "vision_imu.causal", "vision_imu_gps.causal"}
    # the joint filter's output is smoothed; its causal estimate stands beside it
    assert doc["models"]["vision_imu_gps"]["n_smoother_passes"] == 1.0
    assert doc["models"]["vision_imu_gps.causal"]["n_smoother_passes"] == 0.0
    # the GPS-aided filter's innovation log-likelihood, for models that fuse GPS only
    assert np.isfinite(doc["models"]["vision_imu_gps"]["gps_loglik"])
    assert doc["models"]["vision_imu_gps"]["gps_loglik"] < 0.0
    assert "gps_loglik" not in doc["models"]["vision_imu"]
    assert (doc["models"]["vision_imu_gps.causal"]["ate_rmse_m"]
            != doc["models"]["vision_imu_gps"]["ate_rmse_m"])
    assert all(k.endswith(("_m", "_s", "_pct", "_rad", "_deg", "_px", "_100m", "_scale"))
               or k.startswith(("n_", "vo_", "gps_", "nees_", "pos_3sigma_"))  # no unit: NEES
               for m in doc["models"].values() for k in m)
    gt = read_kitti_poses(tmp_path / "trajectories" / "ground_truth.kitti.txt")
    for model in doc["models"]:
        kitti = read_kitti_poses(tmp_path / "trajectories" / f"{model}.kitti.txt")
        tum = read_tum(tmp_path / "trajectories" / f"{model}.tum.txt")
        assert len(kitti) == len(tum) == len(gt)  # a KITTI file has one pose per frame
        np.testing.assert_allclose(tum.p_world_m, kitti[:, :3, 3], atol=1e-9)
        assert tum.t_s[0] >= 0 and np.all(np.diff(tum.t_s) > 0)
    # cam0 in the first cam0 frame: the ground truth starts at the identity
    np.testing.assert_allclose(gt[0], np.eye(4), atol=1e-9)
    vision = read_kitti_poses(tmp_path / "trajectories" / "vision.kitti.txt")
    np.testing.assert_allclose(vision[0], np.eye(4), atol=1e-9)
    assert not list(tmp_path.glob(".partial-*"))


def test_model_with_gaps_is_written_as_tum_only(shared_cache: Path, tmp_path: Path) -> None:
    """GPS alone has no pose inside an outage: no KITTI file (line k = frame k) for it."""
    run_and_write(compose_plain(shared_cache, ["sensors=imu_gps", "gps.outages_s=[[2,3]]"]),
                  tmp_path)
    traj = tmp_path / "trajectories"
    n_frames = len(read_tum(traj / "imu.tum.txt"))
    gps = read_tum(traj / "gps.tum.txt")
    assert 0 < len(gps) < n_frames
    assert not (traj / "gps.kitti.txt").exists()
    for model in ("imu", "imu_gps", "ground_truth"):
        assert len(read_kitti_poses(traj / f"{model}.kitti.txt")) == n_frames


def test_report_mode_rebuilds_from_cache_only(shared_cache: Path, tmp_path: Path,
                                              counter) -> None:
    calls, on_call = counter
    plain = compose_plain(shared_cache)
    run_and_write(plain, tmp_path)
    before = {p.name: p.read_bytes() for p in (tmp_path / "plots").iterdir()}
    md = (tmp_path / "report.md").read_bytes()
    (tmp_path / "report.md").unlink()
    for p in (tmp_path / "plots").iterdir():
        p.unlink()
    import odofuse.pipeline.runner as runner

    real = runner.run_dag

    def counting(*a, **kw):
        kw["on_call"] = on_call
        return real(*a, **kw)

    runner_patch = pytest.MonkeyPatch()
    runner_patch.setattr("odofuse.pipeline.app.run_dag", counting)
    try:
        rebuild_report({**plain, "report": {**plain["report"], "run_dir": str(tmp_path)}})
    finally:
        runner_patch.undo()
    assert sum(calls.values()) == 0
    assert (tmp_path / "report.md").read_bytes() == md
    assert {p.name: p.read_bytes() for p in (tmp_path / "plots").iterdir()} == before


def _cli(args: list[str], cwd: Path, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(cwd / "outputs"), "CI": "1"}
    return subprocess.run([sys.executable, "-m", "odofuse", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600, **kw)


def test_misspelt_override_fails_clearly(tmp_path: Path) -> None:
    res = _cli(["vo.detectr=orb"], tmp_path)
    assert res.returncode == 2  # a config error exits 2, like odofuse's own input errors
    assert "vo.detectr" in res.stderr
    res = _cli(["gps.service=GALILEO", *TINY, "sensors=imu_gps"], tmp_path)
    assert res.returncode == 2
    assert "gps.service" in res.stderr and "SPS" in res.stderr
    res = _cli(["dataset=kitti_raw", f"dataset.root={tmp_path / 'nowhere'}"], tmp_path)
    assert res.returncode != 0 and "nowhere" in res.stderr


def test_sigkill_mid_step_then_rerun_recomputes(tmp_path: Path) -> None:
    """Kill a run while vo is computing; the next run recomputes vo and reads no partial entry.

    The SIFT VO on one thread (about 6 s for these 200 frames; the default KLT takes 1.5 s)
    keeps the kill inside the step."""
    run_dir = tmp_path / "killed"
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "outputs"), "CI": "1"}
    args = [*TINY, "dataset.synthetic.route.n_frames=200", "vo=sift", "runtime.threads=1",
            "calibration=same_sequence", f"hydra.run.dir={run_dir}"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "odofuse", *args], cwd=tmp_path, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 300
    for line in proc.stdout:
        if "running step vo" in line or time.time() > deadline:
            break
    time.sleep(0.5)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(30)
    cache = tmp_path / "outputs" / "cache"
    assert not list((cache / "vo").glob("*/*/manifest.json")) if (cache / "vo").exists() else True
    assert not (run_dir / "metrics.json").exists()
    res = _cli(args, tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    steps = {r["step"]: r["cache"] for r in json.loads((run_dir / "steps.json").read_text())}
    assert steps["vo"] == "miss"
    assert len(list((cache / "vo").glob("*/*/manifest.json"))) == 1


def test_multirun_sweep_writes_summary(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    res = _cli(["-m", *TINY, "sensors=imu,gps,imu_gps", f"hydra.sweep.dir={sweep}"], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    import pandas as pd

    table = pd.read_csv(sweep / "summary.csv")
    assert set(table["sensors"]) == {"imu", "gps", "imu_gps"}
    assert (sweep / "summary.md").read_text().count("|") > 10
    assert len(list(sweep.glob("*/metrics.json"))) == 3


def test_the_launching_process_loads_no_scipy() -> None:
    """What a sweep's parent process (and ``--cfg``) imports before it launches the jobs:
    the app, the config schemas and the sweep callback, not scipy (0.3 s of start-up that
    only a job needs; scipy is imported inside the functions that use it)."""
    code = ("import sys; import odofuse.__main__, odofuse.pipeline.app, "
            "odofuse.pipeline.callbacks; from odofuse.pipeline.config import register_configs; "
            "register_configs(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert res.stdout.strip() == "[]", res.stdout[:500]


def test_calibration_on_other_drives_records_no_leakage(shared_cache: Path,
                                                        tmp_path: Path) -> None:
    plain = compose_plain(shared_cache, ["calibration=other_sequences",
                                         "calibration.sequences=[1]"])
    run_and_write(plain, tmp_path)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["calibration"] == {"source": "ground_truth", "sequences": ["synthetic/seed1"],
                                  "leakage": False}
    same = tmp_path / "same"
    run_and_write(compose_plain(shared_cache, ["calibration=same_sequence"]), same)
    other = json.loads((same / "metrics.json").read_text())
    assert other["calibration"]["leakage"] is True
    assert doc["sigmas"]["vision"]["position_m"] != other["sigmas"]["vision"]["position_m"]
    # calibrating on the evaluated drive itself is refused as leakage
    with pytest.raises(Exception, match="leak"):
        run_and_write(compose_plain(shared_cache, ["calibration=other_sequences",
                                                   "calibration.sequences=[0]"]), tmp_path / "x")


def test_the_vision_sigma_is_taken_over_its_horizon(shared_cache: Path,
                                                     tmp_path: Path) -> None:
    """``sigma.vision_horizon_s`` (2 s by default) reaches the vision sigma only: the
    detail names the frames, the IMU's and the GPS's figures are those of one frame."""
    runs = {}
    for h in (0, 2):
        out = tmp_path / f"h{h}"
        run_and_write(compose_plain(shared_cache, [f"sigma.vision_horizon_s={h}"]), out)
        runs[h] = json.loads((out / "metrics.json").read_text())["sigmas"]
    assert "over 20 steps (2 s)" in runs[2]["vision"]["detail"]
    assert "steps" not in runs[0]["vision"]["detail"]
    assert runs[2]["vision"]["orientation_rad"] != runs[0]["vision"]["orientation_rad"]
    for sensor in ("imu", "gps"):
        assert runs[2][sensor] == runs[0][sensor]
    thesis = compose_plain(shared_cache, ["experiment=thesis"])
    assert thesis["sigma"]["vision_horizon_s"] == 0.0
    assert compose_plain(shared_cache)["sigma"]["vision_horizon_s"] == 2.0


def test_the_imu_grade_reaches_the_gyros_yaw_bias_prior(shared_cache: Path,
                                                         tmp_path: Path) -> None:
    """The drive's IMU grade is in ``metrics.json`` with the yaw bias prior it gave the
    vision+IMU filter (decision 0031); a drive without a grade keeps the filter's own figure."""
    info = {}
    for grade in ("custom", "oxts_rt3003"):
        out = tmp_path / grade
        run_and_write(compose_plain(shared_cache, [
            "sensors=vision_imu", f"dataset.synthetic.imu.grade={grade}"]), out)
        info[grade] = json.loads((out / "metrics.json").read_text())["info"]
    assert info["custom"]["imu_grade"] is None
    assert info["custom"]["gyro_yaw_bias_prior"] == {
        "imu_grade": None, "gyro_yaw_bias_sigma_radps": 0.001,
        "source": "fusion.joint.vo.init_gyro_bias_sigma_radps"}
    oxts = info["oxts_rt3003"]["gyro_yaw_bias_prior"]
    assert info["oxts_rt3003"]["imu_grade"] == "oxts_rt3003"
    assert oxts["source"] == "IMU grade oxts_rt3003"
    assert oxts["gyro_yaw_bias_sigma_radps"] == pytest.approx(np.radians(2.0) / 3600.0)
    # the gyro model with VO follows the drive's records (decision 0035): instantaneous
    # rates take the trapezoid; the density is the grade's random walk or the custom IMU's
    for grade, density in (("custom", 0.001 * np.sqrt(0.1)),
                           ("oxts_rt3003", np.radians(0.2) / 60.0)):
        assert info[grade]["imu_rates"] == "instantaneous"
        gyro = info[grade]["gyro_with_vo"]
        assert (gyro["gyro_end_weight"], gyro["end_weight_source"]) == (
            0.5, "imu_rates instantaneous")
        assert gyro["gyro_noise_density_radps_per_sqrt_hz"] == pytest.approx(density)


def test_sweep_report_mode_recomputes_nothing(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    res = _cli(["-m", *TINY, "sensors=imu,imu_gps", f"hydra.sweep.dir={sweep}"], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (sweep / "summary.csv").unlink()
    res = _cli(["mode=report", f"report.run_dir={sweep}", f"hydra.run.dir={tmp_path / 'rep'}"],
               tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (sweep / "summary.csv").is_file()
    for job in sweep.glob("*/steps.json"):
        caches = {r["cache"] for r in json.loads(job.read_text())}
        assert caches <= {"hit", "uncached"}


def test_cli_conventions_job_name_streams_and_one_error(tmp_path: Path) -> None:
    res = _cli(["--help"], tmp_path)
    assert res.returncode == 0 and res.stdout.startswith("odofuse: car odometry")
    run_dir = tmp_path / "run"
    res = _cli([*TINY, "sensors=imu_gps", f"hydra.run.dir={run_dir}"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (run_dir / "odofuse.log").is_file() and not list(run_dir.glob("__main__*.log"))
    assert "running step" in res.stderr and "running step" not in res.stdout  # logs: stderr
    assert "Standard metrics" in res.stdout and "Standard metrics" not in res.stderr
    assert "running step" in (run_dir / "odofuse.log").read_text()
    res = _cli([*TINY, "sensors=imu_gps", "fusion.particles=0",
                f"hydra.run.dir={tmp_path / 'bad'}"], tmp_path)
    assert res.returncode == 2
    assert res.stderr.count("fusion.particles") == 1, res.stderr  # reported once
    assert res.stdout == ""
