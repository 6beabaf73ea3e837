"""Robustness end to end: faults as config, bad input, cache integrity, concurrent sweeps."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from odofuse.errors import DataFormatError, MissingDataError, OdofuseError
from odofuse.pipeline.app import execute, run_and_write
from odofuse.pipeline.cache import Cache
from tests.pipeline.conftest import TINY, compose_plain

REPO = Path(__file__).resolve().parents[2]
DATE, DRIVE = "2030_01_01", "0001"


# ------------------------------------------------------------------------------ helpers
@pytest.fixture(scope="module")
def tiny_drive(shared_cache: Path) -> Path:
    """The tiny synthetic drive in KITTI raw layout (read-only: copy it before altering)."""
    results, _ = execute(compose_plain(shared_cache, ["sensors=imu_gps"]), wanted=("dataset",))
    return Path(results["dataset"].source)


def _copy(tiny_drive: Path, tmp_path: Path) -> Path:
    root = tmp_path / "raw"
    shutil.copytree(tiny_drive, root)
    return root


def _drive_dir(root: Path) -> Path:
    return root / DATE / f"{DATE}_drive_{DRIVE}_sync"


def _raw(root: Path, *extra: str) -> list[str]:
    # unquoted, as a user types it: YAML reads 2030_01_01 as an integer (see raw_date)
    return ["dataset=kitti_raw", f"dataset.root={root}", f"dataset.date={DATE}",
            f"dataset.drive={DRIVE}", *extra]


def _assert_nothing_half_written(run_dir: Path, cache_root: Path) -> None:
    for name in ("config.yaml", "steps.json", "metrics.json", "report.md"):
        assert not (run_dir / name).exists(), f"{name} written by a failed run"
    if run_dir.exists():
        assert not list(run_dir.glob(".partial-*"))
    if cache_root.exists():
        assert not list(cache_root.glob("*/*/.tmp-*")), "temporary cache entry left behind"
        _assert_cache_verifies(cache_root)


def _entries(cache_root: Path) -> list[tuple[str, str]]:
    return [(m.parents[2].name, m.parent.name) for m in cache_root.glob("*/*/*/manifest.json")
            if m.parents[2].name != "synthetic"]


def _assert_cache_verifies(cache_root: Path) -> None:
    cache = Cache(cache_root)
    for step, key in _entries(cache_root):
        assert cache.has(step, key), f"cache entry {step}/{key[:12]} fails its checksums"


def _fails(plain: dict, run_dir: Path, exc_type: type[OdofuseError], *needles: str) -> str:
    with pytest.raises(exc_type) as info:
        run_and_write(plain, run_dir)
    msg = str(info.value)
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"
    _assert_nothing_half_written(run_dir, Path(plain["paths"]["cache_dir"]))
    return msg


# ------------------------------------------------------------------- faults as config
def test_combined_faults_are_recorded_and_reported_per_window(shared_cache: Path,
                                                              tmp_path: Path) -> None:
    plain = compose_plain(shared_cache, [
        "dataset.last=39", "faults=gps_outage", "faults.gps.outages_s=[[1.5,3.0]]",
        "faults.vision.blackout_s=[[2.0,2.5]]", "faults.vision.mode=drop",
        "faults.imu.timestamp_jitter_s=0.001"])
    run_and_write(plain, tmp_path)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    faults = doc["info"]["faults"]
    assert faults["name"] == "gps_outage" and faults["active"]
    assert faults["gps"]["outages_s"] == [[1.5, 3.0]]
    assert faults["vision"]["blackout_s"] == [[2.0, 2.5]]
    assert faults["imu"]["timestamp_jitter_s"] == 0.001
    assert faults["gps_fixes_removed"] == 15 and faults["vision_fault_frames"] == 5
    for model in ("vision_imu_gps", "vision_imu", "vision", "imu", "gps"):
        figs = doc["models"][model]
        for key in ("fault_gps0_during_rmse_m", "fault_gps0_after10s_rmse_m",
                    "fault_gps0_during_max_m", "fault_gps0_distance_m",
                    "fault_vision0_during_rmse_m"):
            assert key in figs, (model, key)
    fused = doc["models"]["vision_imu_gps"]
    assert fused["fault_gps0_during_rmse_m"] is not None
    assert np.isfinite(fused["ate_rmse_m"])
    cfg = (tmp_path / "config.yaml").read_text()
    assert "outages_s" in cfg and "seed: 0" in cfg


def test_gps_jumps_are_gated_by_the_default_filter(shared_cache: Path, tmp_path: Path) -> None:
    over = ["sensors=imu_gps"]
    run_and_write(compose_plain(shared_cache, over), tmp_path / "clean")
    run_and_write(compose_plain(shared_cache, [*over, "faults=gps_jumps",
                                               "faults.gps.jump_fraction=0.1"]), tmp_path / "j")
    clean = json.loads((tmp_path / "clean" / "metrics.json").read_text())["models"]["imu_gps"]
    doc = json.loads((tmp_path / "j" / "metrics.json").read_text())
    jumped = doc["models"]["imu_gps"]
    n_jumps = doc["info"]["faults"]["gps_jumps"]
    assert n_jumps >= 2
    assert jumped["gps_rejected"] >= 0.8 * n_jumps
    assert jumped["ate_rmse_m"] <= 1.5 * clean["ate_rmse_m"] + 0.1
    # the GPS-alone track is not gated: the jumps show there
    gps_clean = json.loads((tmp_path / "clean" / "metrics.json").read_text())["models"]["gps"]
    assert doc["models"]["gps"]["ate_rmse_m"] > gps_clean["ate_rmse_m"]


# ---------------------------------------------------------------------------- bad input
def test_unreadable_image_mid_sequence_names_file_and_frame(tiny_drive: Path,
                                                            tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    bad = _drive_dir(root) / "image_01" / "data" / "0000000004.png"
    bad.write_bytes(b"\x89PNG garbage")
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=vision_imu"))
    msg = _fails(plain, tmp_path / "run", DataFormatError, str(bad), "frame 4")
    assert "on_bad_frame=skip" in msg


def test_unreadable_image_is_skipped_and_counted_when_allowed(tiny_drive: Path,
                                                              tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    (_drive_dir(root) / "image_00" / "data" / "0000000015.png").write_bytes(b"")
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=vision_imu", "dataset.last=29",
                                                 "faults.vision.on_bad_frame=skip"))
    run_and_write(plain, tmp_path / "run")
    doc = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert doc["models"]["vision"]["vo_skipped_frames"] == 1
    assert doc["info"]["faults"]["vision_skipped_frames"] == [15]
    assert doc["models"]["vision"]["vo_failed_pairs"] >= 1
    assert np.isfinite(doc["models"]["vision_imu"]["ate_rmse_m"])


def test_missing_image_mid_sequence_names_the_folder(tiny_drive: Path, tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    (_drive_dir(root) / "image_01" / "data" / "0000000030.png").unlink()
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=vision_imu"))
    _fails(plain, tmp_path / "run", DataFormatError, "image_01")


def test_truncated_oxts_record_names_file_and_line(tiny_drive: Path, tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    rec = _drive_dir(root) / "oxts" / "data" / "0000000020.txt"
    rec.write_text(" ".join(rec.read_text().split()[:12]))
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=imu_gps"))
    _fails(plain, tmp_path / "run", DataFormatError, f"{rec}:1", "values")


def test_truncated_oxts_folder_is_an_error(tiny_drive: Path, tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    data = _drive_dir(root) / "oxts" / "data"
    for p in sorted(data.iterdir())[40:]:
        p.unlink()
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=imu_gps"))
    _fails(plain, tmp_path / "run", DataFormatError, "oxts")


def test_nan_in_oxts_names_file_and_line(tiny_drive: Path, tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    rec = _drive_dir(root) / "oxts" / "data" / "0000000007.txt"
    vals = rec.read_text().split()
    vals[11] = "nan"
    rec.write_text(" ".join(vals) + "\n")
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=imu_gps"))
    _fails(plain, tmp_path / "run", DataFormatError, f"{rec}:1", "NaN")


def test_zero_baseline_calibration_is_an_error(tiny_drive: Path, tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    calib = root / DATE / "calib_cam_to_cam.txt"
    lines = []
    for line in calib.read_text().splitlines():
        if line.startswith("P_rect_01:"):
            vals = line.split()
            vals[4] = "0.0"  # P[0, 3] = -fx * baseline
            line = " ".join(vals)
        lines.append(line)
    calib.write_text("\n".join(lines) + "\n")
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=vision_imu"))
    _fails(plain, tmp_path / "run", DataFormatError, "baseline", str(root / DATE))


def test_empty_sequence_is_an_error(tiny_drive: Path, tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=imu_gps", "dataset.first=59"))
    _fails(plain, tmp_path / "run", MissingDataError, "frame")
    data = _drive_dir(root) / "oxts" / "data"
    for p in data.iterdir():
        p.unlink()
    plain = compose_plain(tmp_path / "out", _raw(root, "sensors=imu_gps"))
    _fails(plain, tmp_path / "run2", DataFormatError, str(data))


def test_cli_bad_input_exits_non_zero_naming_the_file(tiny_drive: Path, tmp_path: Path) -> None:
    root = _copy(tiny_drive, tmp_path)
    rec = _drive_dir(root) / "oxts" / "data" / "0000000013.txt"
    rec.write_text(rec.read_text().replace(" ", " nan ", 1))
    run_dir = tmp_path / "run"
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(tmp_path / "out"), "CI": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "odofuse", *TINY, *_raw(root, "sensors=imu_gps"),
         f"hydra.run.dir={run_dir}"],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "odofuse: ERROR:" in proc.stderr and str(rec) in proc.stderr, proc.stderr[-2000:]
    assert proc.stderr.count(str(rec)) == 1, proc.stderr[-2000:]  # reported once
    assert str(rec) not in proc.stdout  # stdout carries results only
    _assert_nothing_half_written(run_dir, tmp_path / "out" / "cache")


# ------------------------------------------------------------------------ cache integrity
def test_tampered_cache_entries_are_recomputed_never_read(tiny_drive: Path, tmp_path: Path,
                                                         counter) -> None:
    calls, on_call = counter
    out = tmp_path / "out"
    over = _raw(tiny_drive, "sensors=imu_gps")
    run_and_write(compose_plain(out, over), tmp_path / "r0")
    first = json.loads((tmp_path / "r0" / "metrics.json").read_text())
    cache_root = out / "cache"
    for k, damage in enumerate(("alter", "truncate", "manifest", "delete")):
        (entry,) = [m.parent for m in cache_root.glob("imu/*/*/manifest.json")]
        files = [p for p in entry.iterdir() if p.name != "manifest.json"]
        victim = max(files, key=lambda p: p.stat().st_size)
        data = bytearray(victim.read_bytes())
        if damage == "alter":  # same size, one byte flipped: only a checksum can tell
            data[len(data) // 2] ^= 0xFF
            victim.write_bytes(bytes(data))
        elif damage == "truncate":
            victim.write_bytes(bytes(data[: len(data) // 2]))
        elif damage == "manifest":
            (entry / "manifest.json").write_text("{ not json")
        else:
            victim.unlink()
        calls.clear()
        run_dir = tmp_path / f"r{k + 1}"
        run_and_write(compose_plain(out, over), run_dir, on_call=on_call)
        assert calls["imu"] == 1, f"{damage}: the damaged entry must be recomputed"
        assert calls["gps"] == 0, f"{damage}: undamaged entries stay hits"
        steps = {r["step"]: r["cache"] for r in json.loads((run_dir / "steps.json").read_text())}
        assert steps["imu"] == "miss" and steps["gps"] == "hit", damage
        second = json.loads((run_dir / "metrics.json").read_text())
        assert second["models"] == first["models"], damage
        _assert_cache_verifies(cache_root)
        assert not list(cache_root.glob("imu/*/.trash-*"))


def test_two_identical_concurrent_sweeps_are_consistent(tiny_drive: Path,
                                                         tmp_path: Path) -> None:
    out = tmp_path / "out"
    env = {**os.environ, "ODOFUSE_OUTPUT_DIR": str(out), "CI": "1"}
    procs = []
    for k in range(2):
        cmd = [sys.executable, "-m", "odofuse", "-m", *TINY, *_raw(tiny_drive),
               "sensors=imu_gps,gps", "hydra.launcher.n_jobs=1",
               f"hydra.sweep.dir={tmp_path / f'sweep{k}'}"]
        procs.append(subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True))
    for p in procs:
        _, err = p.communicate(timeout=240)
        assert p.returncode == 0, err[-3000:]
    cache_root = out / "cache"
    assert not list(cache_root.glob("*/*/.tmp-*"))
    assert len(_entries(cache_root)) >= 6
    _assert_cache_verifies(cache_root)
    for job in ("0", "1"):
        a = json.loads((tmp_path / "sweep0" / job / "metrics.json").read_text())
        b = json.loads((tmp_path / "sweep1" / job / "metrics.json").read_text())
        assert a["models"] == b["models"]
        assert (tmp_path / "sweep0" / job / "trajectories").is_dir()
    assert (tmp_path / "sweep0" / "summary.csv").is_file()
    assert (tmp_path / "sweep1" / "summary.csv").is_file()
