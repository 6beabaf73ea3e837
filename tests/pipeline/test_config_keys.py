"""Every config key a step is given is read by some step (no dead keys)."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pytest

import odofuse.pipeline.runner as runner
from odofuse.io.rosbag_write import write_kitti_raw_bag
from odofuse.pipeline.app import execute
from tests.pipeline.conftest import compose_plain
from tests.pipeline.test_preflight import _odometry_from_raw

DATE, DRIVE = "2030_01_01", "0001"
# keys no step reads by design: where outputs go, how fast, and the other modes' settings
NOT_STEP_KEYS = ("mode", "paths.output_dir", "runtime.", "eval.", "report.run_dir", "cache.",
                 "experiment.description", "sensors.name", "hydra")  # sensors.name: a label


class _Recording(dict):
    """A dict that records which (dotted) keys are read through it."""

    def __init__(self, data: dict, prefix: str, seen: set[str]) -> None:
        super().__init__({k: _wrap(v, f"{prefix}{k}.", seen) for k, v in data.items()})
        self._prefix, self._seen = prefix, seen

    def __getitem__(self, key: str) -> Any:
        self._seen.add(f"{self._prefix}{key}")
        return super().__getitem__(key)

    def get(self, key: str, default: Any = None) -> Any:
        if key in self:
            return self[key]
        return default


def _wrap(value: Any, prefix: str, seen: set[str]) -> Any:
    return _Recording(value, prefix, seen) if isinstance(value, dict) else value


def _leaves(d: dict, prefix: str = "") -> set[str]:
    out: set[str] = set()
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out |= _leaves(v, f"{prefix}{k}.")
        else:
            out.add(f"{prefix}{k}")
    return out


@pytest.fixture(scope="module")
def tiny_raw(shared_cache: Path) -> Path:
    results, _ = execute(compose_plain(shared_cache, ["sensors=imu_gps"]), wanted=("dataset",))
    return Path(results["dataset"].source)


def test_every_schema_key_is_read_by_a_step(tiny_raw: Path, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    seen: set[str] = set()
    subtree = runner._subtree
    monkeypatch.setattr(runner, "_subtree", lambda cfg, keys: _Recording(
        subtree(cfg, keys), "", seen))
    raw = tmp_path / "raw"
    shutil.copytree(tiny_raw, raw)
    odo = _odometry_from_raw(tiny_raw, tmp_path / "odo", "07", poses=True)
    bag = write_kitti_raw_bag(raw, DATE, DRIVE, tmp_path / "tiny.bag")
    imu_yaml = tmp_path / "imu.yaml"
    imu_yaml.write_text("imu0: {rostopic: /kitti/oxts/imu, update_rate: 10.0, "
                        "accelerometer_noise_density: 0.01, gyroscope_noise_density: 0.001}\n")
    runs = [
        [],  # the default: synthetic, vision+IMU+GPS, joint filter
        ["fusion=cascade", "sigma=manufacturer", "sensors=imu_gps"],
        ["fusion=ekf", "sensors=imu_gps", "calibration=other_sequences",
         "calibration.sequences=[1]"],
        ["dataset=kitti_raw", f"dataset.root={raw}", f"dataset.date={DATE}",
         f"dataset.drive={DRIVE}", "sensors=imu_gps"],
        ["dataset=kitti_odometry", f"dataset.root={odo}", "dataset.sequence=07",
         "sensors=vision"],
        ["dataset=rosbag", f"dataset.path={bag}", f"dataset.kalibr.imu={imu_yaml}",
         "sensors=imu_gps", "gps.simulate=true"],
    ]
    keys: set[str] = set()
    for overrides in runs:
        plain = compose_plain(tmp_path / "out", overrides)
        keys |= {k for k in _leaves(plain) if not k.startswith(NOT_STEP_KEYS)}
        execute(plain)
    unread = sorted(k for k in keys if k not in seen)
    assert unread == []


@pytest.mark.parametrize(("overrides", "detector", "method"), [
    ([], "klt", "ncc"),  # the default, vo=klt_f2f with depth=ncc_sub
    (["vo=sift"], "sift", "sgbm"),
    (["vo=klt"], "klt", "ncc"),  # each VO option brings its own stereo
    (["vo=klt_dense"], "klt", "ncc"),
    (["vo=thesis"], "sift", "sgbm"),
    (["vo=orb"], "orb", "sparse"),
    (["experiment=thesis"], "sift", "sgbm"),
    (["experiment=fast"], "orb", "sparse"),
    (["vo=klt", "depth=sgbm"], "klt", "sgbm"),  # a depth on the command line still wins
    (["vo=klt_dense", "vo=sift"], "sift", "sgbm"),
])
def test_each_vo_option_brings_its_stereo(tmp_path: Path, overrides: list[str], detector: str,
                                         method: str) -> None:
    from odofuse.vision.depth import DepthParams
    from odofuse.vision.vo import VoParams

    cfg = compose_plain(tmp_path, overrides)
    assert (cfg["vo"]["detector"], cfg["depth"]["method"]) == (detector, method)
    presets = {"vo=klt_dense": VoParams.klt_dense(), "": VoParams.klt_f2f()}
    if " ".join(overrides) in presets:
        # the YAML preset is the Python one
        vo = presets[" ".join(overrides)]
        assert cfg["depth"]["ncc_subpixel"] is True and cfg["vo"]["klt_err_ratio"] == 3.0
        for key, value in cfg["vo"].items():
            assert getattr(vo, key) == value, key
        for key, value in cfg["depth"].items():
            assert getattr(DepthParams.ncc_sub(), key) == value, key
