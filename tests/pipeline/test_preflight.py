"""Runs on what a user has: KITTI odometry without raw data, and errors before any work.

The odometry folder is built from the tiny synthetic drive (KITTI raw layout) in the usual
odometry layout: ``image_0``, ``image_1``, ``calib.txt``, ``times.txt`` and, for a scored
sequence, ``poses/NN.txt``. Nothing here needs ``../shared``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from odofuse.errors import ConfigError
from odofuse.io.kitti import read_raw_timestamps_ns
from odofuse.pipeline.app import execute, run_and_write
from tests.pipeline.conftest import compose_plain

DATE, DRIVE = "2030_01_01", "0001"


@pytest.fixture(scope="module")
def tiny_raw(shared_cache: Path) -> Path:
    """The tiny synthetic drive's KITTI raw root (read-only)."""
    results, _ = execute(compose_plain(shared_cache, ["sensors=imu_gps"]), wanted=("dataset",))
    return Path(results["dataset"].source)


def _odometry_from_raw(raw: Path, out: Path, sequence: str, poses: bool) -> Path:
    """A KITTI odometry root ``out`` holding ``dataset/sequences/<sequence>``."""
    drive = raw / DATE / f"{DATE}_drive_{DRIVE}_sync"
    seq = out / "dataset" / "sequences" / sequence
    for cam_raw, cam_odo in (("image_00", "image_0"), ("image_01", "image_1")):
        (seq / cam_odo).mkdir(parents=True)
        for k, png in enumerate(sorted((drive / cam_raw / "data").glob("*.png"))):
            shutil.copy(png, seq / cam_odo / f"{k:06d}.png")
    rows = {}
    for line in (raw / DATE / "calib_cam_to_cam.txt").read_text().splitlines():
        key, _, values = line.partition(":")
        rows[key.strip()] = values.strip()
    (seq / "calib.txt").write_text(f"P0: {rows['P_rect_00']}\nP1: {rows['P_rect_01']}\n")
    t_ns = read_raw_timestamps_ns(drive / "image_00" / "timestamps.txt")
    (seq / "times.txt").write_text("".join(f"{(t - t_ns[0]) * 1e-9:.6e}\n" for t in t_ns))
    if poses:
        from odofuse.data.loaders import load_kitti_raw

        gt = load_kitti_raw(raw, DATE, DRIVE).ground_truth.T_world_body
        (out / "dataset" / "poses").mkdir(parents=True)
        np.savetxt(out / "dataset" / "poses" / f"{sequence}.txt", gt[:, :3, :].reshape(-1, 12))
    return out


def _odo(root: Path, sequence: str, *extra: str) -> list[str]:
    return ["dataset=kitti_odometry", f"dataset.root={root}", f"dataset.sequence={sequence}",
            *extra]


def _no_cache_entries(cache: Path) -> bool:
    return not [m for m in cache.glob("*/*/*/manifest.json") if m.parents[2].name != "synthetic"]


@pytest.mark.parametrize("vo", ["sift", "orb"])
def test_test_sequence_without_poses_writes_trajectories_and_says_so(
        tiny_raw: Path, tmp_path: Path, vo: str) -> None:
    root = _odometry_from_raw(tiny_raw, tmp_path / "odo", "11", poses=False)
    run = tmp_path / "run"
    plain = compose_plain(tmp_path / "out", _odo(root, "11", "sensors=vision", f"vo={vo}"))
    run_and_write(plain, run)
    steps = {r["step"] for r in json.loads((run / "steps.json").read_text())}
    assert not steps & {"gps", "imu"}, "a vision-only run must not touch the gps/imu steps"
    doc = json.loads((run / "metrics.json").read_text())
    assert doc["info"]["evaluation"].startswith("no ground truth")
    assert "ate_rmse_m" not in doc["models"]["vision"]
    assert "no ground truth" in (run / "report.md").read_text()
    assert "no ground truth" in (run / "report.html").read_text()
    lines = (run / "trajectories" / "vision.kitti.txt").read_text().splitlines()
    assert len(lines) == len(list((root / "dataset/sequences/11/image_0").glob("*.png")))
    assert not (run / "trajectories" / "ground_truth.kitti.txt").exists()


def test_sequence_with_poses_is_scored_without_raw_data(tiny_raw: Path, tmp_path: Path) -> None:
    root = _odometry_from_raw(tiny_raw, tmp_path / "odo", "07", poses=True)
    run = tmp_path / "run"
    run_and_write(compose_plain(tmp_path / "out", _odo(root, "07", "sensors=vision")), run)
    doc = json.loads((run / "metrics.json").read_text())
    assert doc["info"]["evaluation"].startswith("scored against")
    assert 0.0 <= doc["models"]["vision"]["ate_rmse_m"] < 1.0
    # the folder holding sequences/ and poses/ works as dataset.root too
    run2 = tmp_path / "run2"
    run_and_write(compose_plain(tmp_path / "out", _odo(root / "dataset", "07",
                                                       "sensors=vision")), run2)
    assert json.loads((run2 / "metrics.json").read_text())["models"]["vision"][
        "ate_rmse_m"] == doc["models"]["vision"]["ate_rmse_m"]


@pytest.mark.parametrize("sensors", ["imu", "gps", "vision_imu_gps", "imu_gps"])
def test_imu_or_gps_without_raw_root_fails_before_any_step(
        tiny_raw: Path, tmp_path: Path, sensors: str) -> None:
    root = _odometry_from_raw(tiny_raw, tmp_path / "odo", "07", poses=True)
    calls: list[str] = []
    plain = compose_plain(tmp_path / "out", _odo(root, "07", f"sensors={sensors}"))
    with pytest.raises(ConfigError, match=r"dataset\.raw_root") as err:
        run_and_write(plain, tmp_path / "run", on_call=calls.append)
    assert f"sensors={sensors}" in str(err.value)
    assert calls == [] and _no_cache_entries(tmp_path / "out" / "cache")
    assert not (tmp_path / "run" / "metrics.json").exists()


def test_vision_on_an_oxts_only_drive_fails_before_any_step(tiny_raw: Path,
                                                             tmp_path: Path) -> None:
    root = tmp_path / "raw"
    shutil.copytree(tiny_raw, root)
    drive = root / DATE / f"{DATE}_drive_{DRIVE}_sync"
    shutil.rmtree(drive / "image_00")
    shutil.rmtree(drive / "image_01")
    calls: list[str] = []
    plain = compose_plain(tmp_path / "out", ["dataset=kitti_raw", f"dataset.root={root}",
                                             f"dataset.date={DATE}", f"dataset.drive={DRIVE}",
                                             "sensors=vision_imu"])
    with pytest.raises(ConfigError, match="image_00") as err:
        run_and_write(plain, tmp_path / "run", on_call=calls.append)
    assert "sensors=vision_imu" in str(err.value) and "vision" in str(err.value)
    assert calls == [] and _no_cache_entries(tmp_path / "out" / "cache")


@pytest.mark.parametrize(("override", "key"), [
    ("fusion.particles=0", "fusion.particles"),
    ("gps.sigma_m=-1", "gps.sigma_m"),
    ("gps.outages_s=[[5,2]]", "gps.outages_s"),
    ("imu.bias=nowhere", "imu.bias"),
    ("sensors.use=[lidar]", "sensors.use"),
    ("sensors.use=[]", "sensors.use"),
    ("dataset.first=-1", "dataset.first"),
    ("dataset.step=0", "dataset.first/last/step"),
    ("dataset.name=foo", "dataset.name"),
    ("gps.error_model=pink", "gps.error_model"),
    ("sigma.about=median", "sigma.about"),
    ("sigma.vision_horizon_s=-2", "sigma.vision_horizon_s"),
    ("sigma=manufacturer sigma.vision_horizon_s=2", "sigma.vision_horizon_s"),
    ("gps.correlation_time_s=0", "gps.correlation_time_s"),
    ("gps.multipath_rate_hz=-0.1", "gps.multipath_rate_hz"),
    ("dataset.synthetic.imu.grade=mems9000", "dataset.synthetic.imu.grade"),
    ("dataset.synthetic.route.max_grade_pct=-2", "dataset.synthetic.route.max_grade_pct"),
    ("dataset.synthetic.camera.frame_jitter_std_s=0.5",
     "dataset.synthetic.camera.frame_jitter_std_s"),
])
def test_bad_setting_fails_before_the_first_step(tmp_path: Path, override: str,
                                                 key: str) -> None:
    calls: list[str] = []
    plain = compose_plain(tmp_path / "out", ["sensors=imu_gps", *override.split()])
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        run_and_write(plain, tmp_path / "run", on_call=calls.append)
    assert calls == [] and _no_cache_entries(tmp_path / "out" / "cache")


def test_sigma_from_ground_truth_needs_ground_truth_to_fuse(tiny_raw: Path,
                                                            tmp_path: Path) -> None:
    from odofuse.pipeline.preflight import check_dataset

    root = _odometry_from_raw(tiny_raw, tmp_path / "odo", "11", poses=False)
    plain = compose_plain(tmp_path / "out", _odo(root, "11", "sensors=vision_gps",
                                                 f"dataset.raw_root={tiny_raw}"))
    # sequence 11 has no raw drive either: the IMU/GPS check fires first
    with pytest.raises(ConfigError, match="no KITTI raw drive"):
        check_dataset(plain, ["vision", "gps"], fused=True)
    with pytest.raises(ConfigError, match="sigma.source=ground_truth"):
        check_dataset(plain, ["vision"], fused=True)
    check_dataset(plain, ["vision"], fused=False)


def test_sequence_number_without_leading_zero_reads_that_sequence(tiny_raw: Path,
                                                                  tmp_path: Path) -> None:
    root = _odometry_from_raw(tiny_raw, tmp_path / "odo", "07", poses=True)
    run = tmp_path / "run"
    plain = compose_plain(tmp_path / "out", _odo(root, "7", "sensors=vision", "dataset.last=9"))
    assert plain["dataset"]["sequence"] == "7"
    run_and_write(plain, run)
    doc = json.loads((run / "metrics.json").read_text())
    assert doc["info"]["evaluation"].startswith("scored against")
    assert "kitti_odometry/07" in (run / "report.md").read_text()


def test_missing_sequence_is_named_not_blamed_on_the_sensors(tiny_raw: Path,
                                                             tmp_path: Path) -> None:
    root = _odometry_from_raw(tiny_raw, tmp_path / "odo", "07", poses=True)
    calls: list[str] = []
    plain = compose_plain(tmp_path / "out", _odo(root, "08", "sensors=vision"))
    with pytest.raises(ConfigError) as err:
        run_and_write(plain, tmp_path / "run", on_call=calls.append)
    assert str(err.value) == (f"dataset.sequence: sequence 08 not found under "
                              f"{root / 'dataset' / 'sequences'}; found: 07")
    assert calls == [] and _no_cache_entries(tmp_path / "out" / "cache")
