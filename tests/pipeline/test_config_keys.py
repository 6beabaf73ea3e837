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
    cfg = compose_plain(tmp_path, overrides)
    assert (cfg["vo"]["features"]["detector"], cfg["depth"]["method"]) == (detector, method)


def test_the_vo_key_holds_only_the_chosen_options_settings(tmp_path: Path) -> None:
    """A ``vo=sift`` run's vo-step key holds the settings of SIFT, SGBM and the LM
    refinement and no KLT, NCC or stereo-BA one; a KLT or NCC setting on such a run fails
    at compose time; a setting the chosen option reads changes the key."""
    from dataclasses import fields

    from hydra.errors import ConfigCompositionException

    from odofuse.pipeline.dag import load_dag
    from odofuse.vision.depth import NccParams, SgbmParams
    from odofuse.vision.vo import KltFeatures, LmRefine, SiftFeatures, StereoBaRefine

    spec = load_dag().steps["vo"]

    def key(overrides: list[str]) -> Any:
        return spec.key_config(runner._subtree(compose_plain(tmp_path, overrides), spec.config))

    def names(cls: type) -> set[str]:
        return {f.name for f in fields(cls)}

    sift = key(["vo=sift"])
    assert set(sift["vo"]["features"]) == names(SiftFeatures) | {"detector"}
    assert set(sift["vo"]["refine"]) == names(LmRefine) | {"method"}
    assert set(sift["depth"]) == names(SgbmParams) | {"method"}
    unread = (names(KltFeatures) | names(NccParams) | names(StereoBaRefine)) - (
        names(SiftFeatures) | names(SgbmParams) | names(LmRefine))
    assert unread and not {k.rsplit(".", 1)[-1] for k in _leaves(sift)} & unread
    for bad in ("vo.features.win_px=5", "vo.features.max_age=2", "depth.subpixel=true",
                "vo.refine.huber_px=2.0"):
        with pytest.raises(ConfigCompositionException, match=bad.split("=")[0]):
            compose_plain(tmp_path, ["vo=sift", bad])
    assert key(["vo=sift", "vo.features.ratio=0.7"]) != sift
    assert key(["vo=klt", "vo.features.win_px=5"]) != key(["vo=klt"])


def test_an_option_node_with_keys_its_option_does_not_read_fails(tmp_path: Path) -> None:
    """A composed node whose option name was changed by a key override (``depth.method=bm``
    on SGBM settings, ``vo.features.detector=sift`` on KLT ones), or names no option, fails
    before any step runs, naming the keys."""
    from odofuse.errors import ConfigError
    from odofuse.pipeline.vision_params import depth_params, vo_params

    cfg = compose_plain(tmp_path, ["vo=sift", "depth.method=bm"])
    with pytest.raises(ConfigError, match=r"depth: mode, p1, p2 not read by depth.method=bm"):
        depth_params(cfg["depth"])
    cfg = compose_plain(tmp_path, ["vo=klt", "vo.features.detector=sift"])
    with pytest.raises(ConfigError, match=r"vo.features: .*win_px not read"):
        vo_params(cfg["vo"])
    with pytest.raises(ConfigError, match="depth.method: 'zncc' is not one of"):
        depth_params({"method": "zncc"})
    assert depth_params(compose_plain(tmp_path, ["depth=bm"])["depth"]).method == "bm"
