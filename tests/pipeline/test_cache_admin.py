"""``odofuse mode=cache``: size per step, pruning by age and size, never a held entry."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from odofuse.errors import ConfigError
from odofuse.io.locks import release_held, try_exclusive
from odofuse.pipeline.cache import Cache
from odofuse.pipeline.cache_admin import cache_table, prune_cache, scan_cache

REPO = Path(__file__).resolve().parents[2]
DAY_S = 86400.0


def _store(cache: Cache, step: str, key: str, n_floats: int, age_days: float) -> Path:
    cache.store(step, key, {"x": np.zeros(n_floats)}, meta={})
    entry = cache.entry_dir(step, key)
    stamp = time.time() - age_days * DAY_S
    os.utime(entry, (stamp, stamp))
    return entry


@pytest.fixture
def filled(tmp_path: Path) -> Cache:
    """vo: two entries (10 and 5 days unused), gps: one (1 day), a synthetic drive (20 days),
    and a writer's temporary folder two days old."""
    cache = Cache(tmp_path / "cache")
    _store(cache, "vo", "a" * 64, 40000, 10)
    _store(cache, "vo", "b" * 64, 40000, 5)
    _store(cache, "gps", "c" * 64, 1000, 1)
    drive = tmp_path / "cache" / "synthetic" / ("d" * 64)
    (drive / "x").mkdir(parents=True)
    (drive / "x" / "img.png").write_bytes(b"\0" * 50000)
    old = time.time() - 20 * DAY_S
    os.utime(drive, (old, old))
    tmp = tmp_path / "cache" / "vo" / "ee" / f".tmp-{'e' * 64}-123-abcd"
    tmp.mkdir(parents=True)
    (tmp / "arrays.npz").write_bytes(b"\0" * 100)
    os.utime(tmp, (time.time() - 2 * DAY_S,) * 2)
    return cache


def _steps(cache: Cache) -> dict[str, int]:
    entries, _ = scan_cache(cache.root)
    out: dict[str, int] = {}
    for e in entries:
        out[e.step] = out.get(e.step, 0) + 1
    return out


def test_scan_sizes_per_step(filled: Cache) -> None:
    entries, leftovers = scan_cache(filled.root)
    assert sorted((e.step, e.path.name[:1]) for e in entries) == [
        ("gps", "c"), ("synthetic", "d"), ("vo", "a"), ("vo", "b")]
    assert [p.path.name[:5] for p in leftovers] == [".tmp-"]
    rows = {r[0]: r for r in cache_table(entries)}
    vo = [e for e in entries if e.step == "vo"]
    assert rows["vo"][1] == "2" and sum(e.size_bytes for e in vo) > 2 * 40000 * 8
    assert rows["total"][1] == "4"
    assert list(rows) == ["vo", "synthetic", "gps", "total"]  # largest first


def test_prune_by_age_removes_entries_unused_that_long(filled: Cache) -> None:
    res = prune_cache(filled.root, max_age_days=7, dry_run=True)
    assert sorted(e.path.name[:1] for e in res.removed) == ["a", "d"]
    assert _steps(filled) == {"vo": 2, "gps": 1, "synthetic": 1}  # a dry run removes nothing
    res = prune_cache(filled.root, max_age_days=7)
    assert _steps(filled) == {"vo": 1, "gps": 1}
    assert [e.path.name[:5] for e in res.leftovers_removed] == [".tmp-"]
    assert not list(filled.root.glob("vo/*/.tmp-*"))
    assert not (filled.root / "vo" / "aa" / f".lock-{'a' * 64}").exists()
    assert filled.load("vo", "b" * 64) is not None


def test_prune_by_size_goes_least_recently_used_first(filled: Cache) -> None:
    # reading the oldest vo entry makes it the most recently used
    assert filled.load("vo", "a" * 64) is not None
    entries, _ = scan_cache(filled.root)
    keep = next(e for e in entries if e.path.name.startswith("a")).size_bytes
    res = prune_cache(filled.root, max_gb=(keep + 10) / 1e9)
    assert [e.path.name[:1] for e in res.removed] == ["d", "b", "c"]
    assert _steps(filled) == {"vo": 1}
    assert filled.load("vo", "a" * 64) is not None


_HOLD = """
import sys, time
from pathlib import Path
from odofuse.pipeline.cache import Cache
from odofuse.io.locks import hold_shared
cache = Cache(Path(sys.argv[1]))
if sys.argv[2] == "compute":
    with cache.computing("vo", "b" * 64):
        print("held", flush=True)
        sys.stdin.read()
else:
    hold_shared(cache.root / "synthetic" / (".lock-" + "d" * 64))
    print("held", flush=True)
    sys.stdin.read()
"""


@pytest.mark.parametrize("how", ["compute", "read"])
def test_prune_never_removes_an_entry_a_running_job_holds(filled: Cache, how: str) -> None:
    job = subprocess.Popen([sys.executable, "-c", _HOLD, str(filled.root), how], cwd=REPO,
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert job.stdout.readline().strip() == "held"
        res = prune_cache(filled.root, max_gb=0)
        held = "b" if how == "compute" else "d"
        assert [e.path.name[:1] for e in res.held] == [held]
        assert len(res.removed) == 3
        assert [e.path.name[:1] for e in scan_cache(filled.root)[0]] == [held]
    finally:
        job.communicate("", timeout=30)
    res = prune_cache(filled.root, max_gb=0)  # the job has ended: now it goes
    assert [e.path.name[:1] for e in res.removed] == [held] and not res.held
    assert scan_cache(filled.root)[0] == []


def test_a_loaded_synthetic_drive_is_held_until_the_run_ends(tmp_path: Path) -> None:
    from odofuse.data.loaders import load_synthetic, synthetic_key
    from odofuse.sim.params import CameraRig, Route, SyntheticParams

    params = SyntheticParams(
        camera=CameraRig(image_width_px=64, image_height_px=32, fx_px=50.0, fy_px=50.0,
                         cx_px=31.5, cy_px=15.5, texture_size_px=128),
        route=Route(n_frames=4, rest_start_s=0.0))
    load_synthetic(tmp_path, params, seed=3)
    lock = tmp_path / "synthetic" / f".lock-{synthetic_key(params, 3)}"
    try:
        with try_exclusive(lock) as free:
            assert not free
        assert prune_cache(tmp_path, max_gb=0).held
    finally:
        release_held()
    with try_exclusive(lock) as free:
        assert free
    assert len(prune_cache(tmp_path, max_gb=0).removed) == 1


@pytest.mark.parametrize("key", ["max_gb", "max_age_days"])
def test_negative_limits_are_refused(tmp_path: Path, key: str) -> None:
    with pytest.raises(ConfigError, match="cache.prune_"):
        prune_cache(tmp_path, **{key: -1.0})


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CI": "1"}
    return subprocess.run([sys.executable, "-m", "odofuse", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_cache_command_shows_and_prunes(filled: Cache, tmp_path: Path) -> None:
    run = tmp_path / "run"
    res = _cli(["mode=cache", f"paths.cache_dir={filled.root}", f"hydra.run.dir={run}"],
               tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("| ")]
    assert [ln.split("|")[1].strip() for ln in lines[1:]] == ["vo", "synthetic", "gps",
                                                                 "total"]
    assert not run.exists()  # a cache command leaves no run folder
    res = _cli(["mode=cache", f"paths.cache_dir={filled.root}", f"hydra.run.dir={run}",
                "cache.prune_days=7", "cache.prune_gb=0.00009"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.startswith("removed 3 entries")
    assert _steps(filled) == {"gps": 1}
    res = _cli(["mode=cache", f"paths.cache_dir={filled.root}", f"hydra.run.dir={run}",
                "cache.prune_gb=-1"], tmp_path)
    assert res.returncode == 2
    assert res.stderr.strip() == "odofuse: ERROR: cache.prune_gb: must be a number >= 0, got -1.0"
    assert not run.exists()
