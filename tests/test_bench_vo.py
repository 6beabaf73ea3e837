"""``benchmarks/bench_vo.py``: its drive names (fast-motion variants, the highway) and the
default-against-SIFT summary."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    path = REPO / "benchmarks" / "bench_vo.py"
    sys.path.insert(0, str(path.parent))
    spec = importlib.util.spec_from_file_location("bench_vo", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_highway_is_the_config_preset(bench: ModuleType) -> None:
    p = bench.highway()
    assert p.route.road == "highway" and p.route.max_speed_mps == 27.0
    assert p.route.rest_start_s == 0.0 and p.camera.image_width_px == 1241


@pytest.mark.parametrize("name", ["0039@0", "0039@x", "road66", "06@"])
def test_bad_drive_names_stop_with_a_message(bench: ModuleType, name: str,
                                             tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="step|unknown drive"):
        bench.load_drive(name, tmp_path, tmp_path)


@pytest.mark.kitti
def test_a_step_keeps_every_nth_frame(bench: ModuleType, kitti_root: Path,
                                      tmp_path: Path) -> None:
    full = bench.load_drive("0039", kitti_root, tmp_path)
    fast = bench.load_drive("0039@3", kitti_root, tmp_path)
    assert len(full.t_s) == 160 and len(fast.t_s) == 54
    assert fast.t_s[1] == full.t_s[3]
    assert len(bench.load_drive("0001@2", kitti_root, tmp_path).t_s) == 27


def test_default_against_sift_counts_the_drives_where_it_is_no_worse(
        bench: ModuleType) -> None:
    d, s = bench.DEFAULT, bench.SIFT
    rows = {
        "a": {d: {"rmse": 0.2, "t_err": 0.5}, s: {"rmse": 0.3, "t_err": 0.6}},
        "b": {d: {"rmse": 0.2, "t_err": math.nan}, s: {"rmse": 0.1, "t_err": math.nan}},
        "c": {d: {"rmse": 0.2, "t_err": math.nan}, s: {"rmse": 0.2, "t_err": math.nan}},
        "d": {d: {"rmse": 0.2, "t_err": 0.7}, s: {"rmse": 0.3, "t_err": 0.6}},
        "e": {d: {"rmse": 0.2, "t_err": 0.7}},
        # filled-in truth: the RMSE against the real truth decides, as the pipeline scores
        "f": {d: {"rmse": 0.3, "rmse_real": 0.19, "t_err": math.nan},
              s: {"rmse": 0.2, "rmse_real": 0.20, "t_err": math.nan}},
    }
    lines = bench.default_against_sift(rows)
    assert "on 3 of 5 drives" in lines[0]
    assert [ln.split()[0] for ln in lines[1:]] == ["a", "b", "c", "d", "f"]
    assert [ln.split()[-1] for ln in lines[1:]] == ["worse", "WORSE", "worse", "WORSE", "worse"]
    assert "(real)" in lines[-1] and "(real)" not in lines[1]
