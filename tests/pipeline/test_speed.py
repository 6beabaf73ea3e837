"""The vehicle-speed sensor in a run: the sensor set is checked before work, and on the long
synthetic drive the speed holds the causal track through a 20 s GPS outage."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from odofuse.__main__ import CONF_DIR
from odofuse.errors import ConfigError
from odofuse.pipeline.app import execute, run_and_write
from odofuse.pipeline.config import register_configs
from tests.pipeline.conftest import compose_plain

DATE, DRIVE = "2030_01_01", "0001"


@pytest.fixture(scope="module")
def tiny_raw(shared_cache: Path) -> Path:
    """The tiny synthetic drive's KITTI raw root (read-only)."""
    results, _ = execute(compose_plain(shared_cache, ["sensors=imu_gps"]), wanted=("dataset",))
    return Path(results["dataset"].source)


@pytest.mark.parametrize(("overrides", "match"), [
    (["sensors.use=[gps,speed]"], "add imu"),
    (["sensors=imu_gps_speed", "fusion=ekf"], "joint estimator only"),
    (["sensors.use=[imu,gps,wheels]"], "vision, imu, gps, speed"),
])
def test_bad_speed_set_up_fails_before_any_step(tmp_path: Path, overrides: list[str],
                                                match: str) -> None:
    calls: list[str] = []
    plain = compose_plain(tmp_path / "out", overrides)
    with pytest.raises(ConfigError, match=match):
        run_and_write(plain, tmp_path / "run", on_call=calls.append)
    assert calls == []


def test_speed_on_a_drive_without_speed_fails_before_any_step(tiny_raw: Path,
                                                              tmp_path: Path) -> None:
    """A KITTI raw drive (the tiny synthetic one without its speed records)."""
    root = tmp_path / "raw"
    shutil.copytree(tiny_raw, root)
    shutil.rmtree(root / DATE / f"{DATE}_drive_{DRIVE}_sync" / "speed")
    calls: list[str] = []
    plain = compose_plain(tmp_path / "out", ["dataset=kitti_raw", f"dataset.root={root}",
                                             f"dataset.date={DATE}", f"dataset.drive={DRIVE}",
                                             "sensors=imu_gps_speed"])
    with pytest.raises(ConfigError, match="speed needs vehicle speed") as err:
        run_and_write(plain, tmp_path / "run", on_call=calls.append)
    assert "sensors=imu_gps_speed" in str(err.value) and "speed.txt" in str(err.value)
    assert calls == []
    # with its speed records the same drive runs, read by the KITTI raw reader
    plain = compose_plain(tmp_path / "out", ["dataset=kitti_raw", f"dataset.root={tiny_raw}",
                                             f"dataset.date={DATE}", f"dataset.drive={DRIVE}",
                                             "sensors=imu_gps_speed"])
    results, _ = execute(plain, wanted=("fusion",))
    assert set(results["fusion"]) == {"imu_gps_speed"}
    assert results["fusion"]["imu_gps_speed"].info["n_speed_updates"] == 60


def _outage_error_m(out: Path, sensors: str) -> float:
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        cfg = compose("config", overrides=[
            f"paths.output_dir={out}", "runtime.progress=false", "dataset=synthetic_long",
            "dataset.synthetic.camera.render_images=false", "dataset.last=999",
            f"sensors={sensors}", "gps.outages_s=[[60,80]]"])
    results, _ = execute(OmegaConf.to_container(cfg, resolve=True), wanted=("metrics",))
    model = "imu_gps_speed" if "speed" in sensors else "imu_gps"
    return float(results["metrics"]["models"][f"{model}.causal"]["fault_gps0_during_rmse_m"])


def test_speed_halves_the_causal_error_in_a_gps_outage(tmp_path: Path) -> None:
    """100 s of the long synthetic drive (OXTS-grade IMU, wheel speed with a 1 % scale
    error), GPS off for 20 s of cruise at 13 m/s: the speed removes the along-track drift;
    what is left is the error at the outage's start and the heading's cross-track drift.
    Each model's position random walk is its own GPS innovations' (the default)."""
    without = _outage_error_m(tmp_path, "imu_gps")
    with_speed = _outage_error_m(tmp_path, "imu_gps_speed")
    # measured: 1.485 m without speed, 0.647 m with it (0.436)
    assert without > 1.19
    assert with_speed < 0.81
    assert with_speed <= 0.5 * without
