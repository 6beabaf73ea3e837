"""``imu.mounting``: a run with a turned IMU estimates the mounting, records it, and fuses
in the car frame."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from odofuse.__main__ import CONF_DIR
from odofuse.pipeline.app import execute
from odofuse.pipeline.config import register_configs

# the default 30 s drive without images (IMU + GPS need none), the IMU turned in the car
DRIVE = ["sensors=imu_gps", "runtime.progress=false",
         "dataset.synthetic.camera.render_images=false"]
TURNED = ["dataset.synthetic.imu.mount_rpy_deg=[0,2,3]"]


def _metrics(output_dir: Path, overrides: list[str]) -> dict[str, Any]:
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        cfg = compose("config", overrides=[f"paths.output_dir={output_dir}", *DRIVE,
                                           *overrides])
    plain = OmegaConf.to_container(cfg, resolve=True)
    results, _ = execute(plain, wanted=("metrics",))
    return results["metrics"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    out = tmp_path_factory.mktemp("mounting")
    return {"level": _metrics(out, []),
            "given": _metrics(out, TURNED),
            "given_true": _metrics(out, TURNED + ["imu.mount_rpy_deg=[0,2,3]"]),
            "estimate": _metrics(out, TURNED + ["imu.mounting=estimate"])}


def test_run_records_the_estimated_mounting(runs: dict[str, dict[str, Any]]) -> None:
    """metrics info.imu_mounting holds the estimate: pitch 2 deg and yaw 3 deg to 0.3 deg
    (measured 2.04 and 3.00 deg on this drive); a given mounting is recorded as given."""
    rec = runs["estimate"]["info"]["imu_mounting"]
    assert rec["method"] == "estimate"
    assert rec["pitch_deg"] == pytest.approx(2.0, abs=0.3)
    assert rec["yaw_deg"] == pytest.approx(3.0, abs=0.3)
    given = runs["given"]["info"]["imu_mounting"]
    assert given["method"] == "given" and given["yaw_deg"] == 0.0


def test_estimated_mounting_restores_the_fusion(runs: dict[str, dict[str, Any]]) -> None:
    """With the turned IMU taken as level the causal IMU+GPS track is worse (measured 0.708 m
    2-D RMS against 0.628 m); with the estimate, or the true mounting given, it is as good as
    with a level IMU."""
    rms = {k: r["models"]["imu_gps.causal"]["position_rms_2d_m"] for k, r in runs.items()}
    assert rms["estimate"] <= 1.02 * rms["level"], rms
    assert rms["given_true"] <= 1.02 * rms["level"], rms  # the true mounting, given
    assert rms["given"] >= 1.1 * rms["estimate"], rms
    rot = {k: r["models"]["imu_gps"]["ate_se3_rot_rmse_deg"] for k, r in runs.items()}
    assert rot["estimate"] <= 1.25 * rot["level"] and rot["given"] > 2.0 * rot["estimate"], rot
