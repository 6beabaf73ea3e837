"""A car log's bag, run with the command line a real one gets: a one-minute drive in a ROS 2
bag (MCAP) with a phone-grade 100 Hz IMU without orientation on ``/imu/data``, 10 Hz fixes
without covariance on ``/gps/fix`` (a slowly varying offset of ~1.5 m), CAN speed on
``/vehicle/speed`` and a reference receiver's NavSatFix on ``/ground_truth/fix``: the
truth has positions only, so only position figures are scored."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from odofuse.__main__ import CONF_DIR
from odofuse.core.geodesy import level_m_to_lla
from odofuse.core.standard_metrics import POSITION_KEYS
from odofuse.io.rosbag_write import write_sensor_bag
from odofuse.pipeline.app import execute, run_and_write
from odofuse.pipeline.config import register_configs
from odofuse.report.evaluate import evaluate_files
from odofuse.sim.drive import synthetic_scene
from odofuse.sim.params import CameraRig, ImuSim, Route, SyntheticParams

TOPICS = {"imu": "/imu/data", "gnss": "/gps/fix", "speed": "/vehicle/speed",
          "truth": "/ground_truth/fix"}
# the drive: 60 s at 100 Hz, a consumer MEMS IMU (BMI160 noise), no images
DRIVE = SyntheticParams(camera=CameraRig(render_images=False), imu=ImuSim(grade="consumer_mems"),
                        route=Route(n_frames=6000, rate_hz=100.0, max_speed_mps=15.0,
                                    rest_start_s=3.0))
T0_NS = 1_700_000_000_000_000_000
ROTATION_WORDS = ("rot", "rpe", "kitti", "heading", "orientation", "drift", "origin")


def _offset_m(n: int, dt_s: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) a receiver's slowly varying error (first-order Gauss-Markov, 20 s correlation
    time, 0.8 m per horizontal axis and 1.2 m vertical) plus white noise (0.3 m, 0.5 m)."""
    a, sd = np.exp(-dt_s / 20.0), np.array([0.8, 0.8, 1.2])
    off = np.zeros((n, 3))
    off[0] = rng.normal(0.0, sd)
    for k in range(1, n):
        off[k] = a * off[k - 1] + np.sqrt(1.0 - a * a) * rng.normal(0.0, sd)
    return off + rng.normal(0.0, [0.3, 0.3, 0.5], (n, 3))


def write_car_bag(out: Path) -> tuple[Path, float]:
    """The bag at ``out``, and the 2-D RMS of its fixes against the reference (m)."""
    scene = synthetic_scene(DRIVE, np.random.default_rng(7))
    rng = np.random.default_rng(3)
    n = len(scene.motion.t_s)
    # a phone's IMU clock: +-1 ms jitter on the 10 ms period
    t_imu = T0_NS + np.round((scene.motion.t_s + rng.uniform(-1e-3, 1e-3, n)) * 1e9)
    t_ns = T0_NS + np.round(scene.motion.t_s * 1e9).astype(np.int64)
    p_m = scene.motion.T_level_imu[:, :3, 3]
    origin = np.array([DRIVE.geo.origin_lat_deg, DRIVE.geo.origin_lon_deg, DRIVE.geo.origin_alt_m])
    k_fix = np.arange(10, n, 10)  # the receiver's first fix 0.1 s after the IMU's first sample
    err = _offset_m(len(k_fix), 0.1, rng)
    k_speed, k_truth = np.arange(0, n, 2), np.arange(0, n, 10)
    bag = write_sensor_bag(
        out, TOPICS, "mcap",
        imu=(t_imu.astype(np.int64), scene.accel_mps2, scene.gyro_radps),
        gnss=(t_ns[k_fix] + 3_000_000, level_m_to_lla(p_m[k_fix] + err, origin)),
        speed=(t_ns[k_speed] + 1_000_000, scene.speed_mps[k_speed]),
        truth=(t_ns[k_truth], level_m_to_lla(p_m[k_truth], origin)))
    return bag, float(np.sqrt(np.mean(np.sum(err[:, :2] ** 2, axis=1))))


@pytest.fixture(scope="module")
def car_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, float]:
    """The bag of :func:`write_car_bag`, and the 2-D RMS of its fixes (m)."""
    return write_car_bag(tmp_path_factory.mktemp("car") / "car_log")


def _plain(out: Path, bag: Path, overrides: list[str]) -> dict[str, Any]:
    """The real log's command line: ``dataset=rosbag``, its four topics, the rest default."""
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        cfg = compose("config", overrides=[
            f"paths.output_dir={out}", "runtime.progress=false", "dataset=rosbag",
            f"dataset.path={bag}", *(f"dataset.topics.{k}={v}" for k, v in TOPICS.items()),
            *overrides])
    return OmegaConf.to_container(cfg, resolve=True)


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("car_runs")


def _no_rotation_figures(metrics: dict[str, Any]) -> None:
    for model, figures in metrics["models"].items():
        assert not [k for k in figures if any(w in k for w in ROTATION_WORDS)], model
    info = metrics["info"]
    assert info["truth_has_orientation"] is False
    assert info["truth"].startswith("positions only: no orientation truth")
    assert "no orientation truth" in info["evaluation"]
    assert info["evo"] and not [k for k in info["evo"] if any(w in k for w in ROTATION_WORDS)]


def test_default_run_scores_positions_and_beats_the_fixes(car_bag: tuple[Path, float],
                                                          out: Path) -> None:
    """``sensors=imu_gps_speed``, everything else default (``sigma=ground_truth``): the run
    writes its folder; the figures are the position ones only; the GPS sigma is measured
    against the reference's positions (the IMU's, which needs the attitude, is not); the
    fused track beats the fixes. Measured: fixes 1.495 m 2-D RMS (2.141 m 3-D), IMU+GPS+speed
    1.351 m (1.914 m), GPS sigma 0.950 m."""
    bag, fixes_rms_m = car_bag
    assert fixes_rms_m == pytest.approx(1.496, abs=1e-3)  # at the fixes' own times
    run = out / "run_speed"
    plain = _plain(out, bag, ["sensors=imu_gps_speed"])
    run_and_write(plain, run)
    metrics = json.loads((run / "metrics.json").read_text())
    _no_rotation_figures(metrics)
    gps, fused = metrics["models"]["gps"], metrics["models"]["imu_gps_speed"]
    # the truth is in the fixes' level frame, about the same origin
    assert gps["ate_rmse_2d_m"] == pytest.approx(fixes_rms_m, rel=0.01)
    assert fused["ate_rmse_2d_m"] < 1.69 and fused["ate_rmse_m"] < 2.39
    assert fused["ate_rmse_2d_m"] < 0.95 * gps["ate_rmse_2d_m"]  # measured 0.904
    assert fused["ate_rmse_m"] < 0.95 * gps["ate_rmse_m"]  # measured 0.894
    gps_info = metrics["info"]["gps"]
    assert gps_info["simulate"] is False and gps_info["n_with_covariance"] == 0
    assert gps_info["sigma_source"] == "ground_truth"
    assert 0.76 < gps_info["sigma_m"] < 1.19
    assert set(metrics["sigmas"]) == {"gps"}
    calibration = execute(plain, wanted=("calibration",), compute=False)[0]["calibration"]
    assert "the GPS is calibrated on its positions" in calibration.detail["note"]
    assert "no orientation truth" in (run / "report.md").read_text()
    assert not (run / "plots" / "heading_error.png").exists()
    assert (run / "plots" / "position_error.png").exists()
    truth = (run / "trajectories" / "ground_truth.tum.txt").read_text()
    assert truth.startswith("# positions only")
    assert not (run / "trajectories" / "ground_truth.kitti.txt").exists()
    assert (run / "trajectories" / "imu_gps_speed.kitti.txt").exists()
    # the written files, scored again (mode=evaluate): the same positions-only figures
    again = evaluate_files(run / "trajectories" / "imu_gps_speed.tum.txt",
                           run / "trajectories" / "ground_truth.tum.txt")
    assert set(again) <= POSITION_KEYS
    assert again["ate_rmse_m"] == pytest.approx(fused["ate_rmse_m"], rel=1e-9)


def test_imu_gps_with_an_estimated_gps_sigma_beats_the_fixes(car_bag: tuple[Path, float],
                                                             out: Path) -> None:
    """``sensors=imu_gps sigma=manufacturer``: nothing states the fixes' sigma (no
    covariance, no ``gps.sigma_m``, no truth calibration), so it is estimated from the
    filter's innovations. On the first 15 s (measured): sigma 0.350 m; IMU+GPS 1.362 m 2-D
    RMS (2.661 m 3-D) against the fixes' 1.442 m (2.769 m)."""
    metrics = execute(_plain(out, car_bag[0], ["sensors=imu_gps", "sigma=manufacturer",
                                               "dataset.last=1499"]),
                      wanted=("metrics",))[0]["metrics"]
    _no_rotation_figures(metrics)
    gps_info = metrics["info"]["gps"]
    assert gps_info["sigma_source"] == "estimated (loglik)"
    assert metrics["sigmas"]["gps"]["source"] == "estimated"
    assert 0.28 < gps_info["sigma_m"] < 0.44
    gps, fused = metrics["models"]["gps"], metrics["models"]["imu_gps"]
    assert fused["ate_rmse_2d_m"] < 1.71 and fused["ate_rmse_m"] < 3.33
    assert fused["ate_rmse_2d_m"] < 0.98 * gps["ate_rmse_2d_m"]  # measured 0.945
    assert fused["ate_rmse_m"] < 0.99 * gps["ate_rmse_m"]  # measured 0.961
