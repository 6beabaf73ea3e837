"""``dataset=euroc`` in a run: the tiny synthetic drive written as an EuRoC ASL folder (IMU at
100 Hz) runs vision+IMU without GPS, with the car-only constraints off and the IMU started
from the truth, and gives the drive's own figures under those settings."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from odofuse.data.euroc_write import write_euroc
from odofuse.errors import ConfigError
from odofuse.pipeline.app import execute, run_and_write
from tests.pipeline.conftest import compose_plain

# the settings dataset=euroc brings, given to the synthetic drive itself
SAME_AS_EUROC = ["imu.init_source=ground_truth", "fusion.joint.nhc.enabled=false",
                 "fusion.joint.zupt.enabled=false",
                 "fusion.joint.nhc.init_mount_pitch_sigma_rad=0",
                 "calibration=same_sequence",  # as an EuRoC run: sigmas from its own truth
                 # an ASL folder states no gyro noise density: the filter's own figure
                 "fusion.joint.vo.gyro_noise_density_radps_per_sqrt_hz=0.001"]


@pytest.fixture(scope="module")
def asl(shared_cache: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    results, _ = execute(compose_plain(shared_cache, ["sensors=vision_imu"]),
                         wanted=("dataset",))
    out = tmp_path_factory.mktemp("euroc") / "tiny_easy"
    write_euroc(results["dataset"], out, imu_per_frame=10)
    return out


def test_vision_imu_run_on_an_euroc_folder(asl: Path, shared_cache: Path,
                                           tmp_path: Path) -> None:
    """Measured: vision ATE 0.0376 m, vision+IMU 0.0369 m over the 6 s drive, the same as the
    drive's own run with the same settings (to 0.12 %: the IMU's first and last samples are
    means over half a window)."""
    run = tmp_path / "run"
    plain = compose_plain(tmp_path / "out", ["dataset=euroc", f"dataset.path={asl}",
                                             "sensors=vision_imu"])
    assert plain["imu"]["init_source"] == "ground_truth"  # imu=truth_start, the dataset's
    run_and_write(plain, run)
    metrics = json.loads((run / "metrics.json").read_text())
    ate = {m: metrics["models"][m]["ate_rmse_m"] for m in ("vision", "vision_imu")}
    assert all(math.isfinite(v) for v in ate.values()), ate
    assert ate["vision"] < 0.048 and ate["vision_imu"] < 0.048, ate
    info = metrics["info"]
    assert info["platform"] == "mav"
    assert info["car_constraints"] == {"platform": "mav", "nhc": False, "zupt": False,
                                       "mounting_angles": False}
    assert info["imu_init"]["source"] == "ground_truth"
    assert "euroc/tiny_easy" in info["evaluation"]
    ref, _ = execute(compose_plain(shared_cache, ["sensors=vision_imu", *SAME_AS_EUROC]),
                     wanted=("metrics",))
    for m, v in ate.items():
        assert v == pytest.approx(ref["metrics"]["models"][m]["ate_rmse_m"], rel=1.5e-3), m


@pytest.mark.parametrize(("overrides", "match"), [
    (["sensors=vision_imu_gps"], "gps needs IMU and GPS .* EuRoC records no GPS"),
    (["sensors=vision_imu", "imu=default"], "imu.init_source=gps: .* use imu=truth_start"),
])
def test_gps_on_euroc_fails_before_any_step(asl: Path, tmp_path: Path, overrides: list[str],
                                            match: str) -> None:
    calls: list[str] = []
    plain = compose_plain(tmp_path / "out", ["dataset=euroc", f"dataset.path={asl}",
                                             *overrides])
    with pytest.raises(ConfigError, match=match):
        run_and_write(plain, tmp_path / "run", on_call=calls.append)
    assert calls == []
