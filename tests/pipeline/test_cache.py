"""Cache: keys, atomic entries, tamper detection, concurrent writers, artefact round trips."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from odofuse.core.types import Trajectory
from odofuse.errors import CacheError
from odofuse.io.artefacts import load_artefact, save_artefact
from odofuse.pipeline.cache import Cache, step_key


def _traj(n: int = 5) -> Trajectory:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3] = np.arange(n)
    return Trajectory(np.arange(n) * 0.1, T, "cam0_first", "cam0")


def test_artefact_round_trip(tmp_path: Path) -> None:
    obj = {"traj": _traj(), "n": 3, "x": float("nan"), "names": ("a", "b"), "raw": b"\x00\x01",
           "nested": [{"a": np.arange(3)}], "none": None, "flag": True}
    save_artefact(tmp_path, obj)
    back = load_artefact(tmp_path)
    assert isinstance(back["traj"], Trajectory)
    np.testing.assert_array_equal(back["traj"].T_world_body, obj["traj"].T_world_body)
    assert back["traj"].world == "cam0_first"
    assert back["n"] == 3 and np.isnan(back["x"]) and back["names"] == ("a", "b")
    assert back["raw"] == b"\x00\x01" and back["none"] is None and back["flag"] is True
    np.testing.assert_array_equal(back["nested"][0]["a"], np.arange(3))


def test_artefact_refuses_foreign_types(tmp_path: Path) -> None:
    with pytest.raises(CacheError):
        save_artefact(tmp_path, {"x": object()})


def test_key_changes_with_each_part() -> None:
    base = step_key("vo", 1, {"vo": {"detector": "sift"}}, {"depth": "k1"}, "fp")
    assert base == step_key("vo", 1, {"vo": {"detector": "sift"}}, {"depth": "k1"}, "fp")
    assert base != step_key("vo", 2, {"vo": {"detector": "sift"}}, {"depth": "k1"}, "fp")
    assert base != step_key("vo", 1, {"vo": {"detector": "orb"}}, {"depth": "k1"}, "fp")
    assert base != step_key("vo", 1, {"vo": {"detector": "sift"}}, {"depth": "k2"}, "fp")
    assert base != step_key("vo", 1, {"vo": {"detector": "sift"}}, {"depth": "k1"}, "fp2")
    assert base != step_key("imu", 1, {"vo": {"detector": "sift"}}, {"depth": "k1"}, "fp")


def test_store_load_and_tamper(tmp_path: Path) -> None:
    cache = Cache(tmp_path)
    cache.store("vo", "ab" * 32, {"traj": _traj()}, meta={"version": 1})
    hit = cache.load("vo", "ab" * 32)
    assert hit is not None and hit[1]["version"] == 1
    # truncate the arrays file: the entry must be detected, discarded and never read
    npz = cache.entry_dir("vo", "ab" * 32) / "arrays.npz"
    npz.write_bytes(npz.read_bytes()[:50])
    assert cache.load("vo", "ab" * 32) is None
    assert not cache.entry_dir("vo", "ab" * 32).exists()


def test_altered_bytes_detected(tmp_path: Path) -> None:
    cache = Cache(tmp_path)
    cache.store("gps", "cd" * 32, {"x": np.zeros(100)}, meta={})
    tree = cache.entry_dir("gps", "cd" * 32) / "tree.json"
    tree.write_text(tree.read_text().replace("a0", "a0 "))
    assert cache.load("gps", "cd" * 32) is None


def test_partial_entry_never_read(tmp_path: Path) -> None:
    """A folder without a manifest (a killed writer) is not an entry."""
    cache = Cache(tmp_path)
    entry = cache.entry_dir("vo", "ef" * 32)
    entry.mkdir(parents=True)
    (entry / "tree.json").write_text("{}")
    assert cache.load("vo", "ef" * 32) is None


def _store_many(root: str, i: int) -> None:
    cache = Cache(Path(root))
    for _ in range(20):
        cache.store("vo", "12" * 32, {"traj": _traj(50), "i": 0}, meta={})


def test_concurrent_writers_leave_one_complete_entry(tmp_path: Path) -> None:
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_store_many, args=(str(tmp_path), i)) for i in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    hit = Cache(tmp_path).load("vo", "12" * 32)
    assert hit is not None and len(hit[0]["traj"]) == 50
    leftovers = [p.name for p in (tmp_path / "vo" / "12").iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_killed_writer_leaves_no_readable_entry(tmp_path: Path) -> None:
    """SIGKILL a process in the middle of writing a big entry; the key stays absent."""
    script = textwrap.dedent(f"""
        import numpy as np, sys
        from pathlib import Path
        import odofuse.io.artefacts as art
        from odofuse.pipeline.cache import Cache
        real = art.np.savez
        def slow(fh, **arrays):
            real(fh, **arrays)
            fh.flush()
            print("WRITING", flush=True)
            import time; time.sleep(60)
        art.np.savez = slow
        Cache(Path({str(tmp_path)!r})).store("vo", "34" * 32, {{"x": np.zeros(10**6)}}, meta={{}})
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "WRITING"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)
    time.sleep(0.1)
    cache = Cache(tmp_path)
    assert cache.load("vo", "34" * 32) is None
    cache.store("vo", "34" * 32, {"x": np.ones(3)}, meta={})
    np.testing.assert_array_equal(cache.load("vo", "34" * 32)[0]["x"], np.ones(3))


def test_artefact_keeps_dict_order(tmp_path: Path) -> None:
    save_artefact(tmp_path, {"zeta": 1, "alpha": {"z": 1, "a": 2}})
    back = load_artefact(tmp_path)
    assert list(back) == ["zeta", "alpha"] and list(back["alpha"]) == ["z", "a"]


def test_concurrent_jobs_compute_an_entry_once(tmp_path: Path) -> None:
    """Two processes that want the same entry: the second waits for the first's lock, then
    finds the entry in the cache instead of computing it again."""
    script = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from odofuse.pipeline.cache import Cache
        cache = Cache(Path({str(tmp_path)!r}))
        with cache.computing("fusion", "cd" * 32):
            if cache.load("fusion", "cd" * 32) is None:
                print("COMPUTING", flush=True)
                time.sleep(1.5)
                cache.store("fusion", "cd" * 32, {{"x": 1}}, meta={{}})
            else:
                print("HIT", flush=True)
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = sorted(p.communicate(timeout=60)[0].strip() for p in procs)
    assert outs == ["COMPUTING", "HIT"]
    assert Cache(tmp_path).load("fusion", "cd" * 32)[0] == {"x": 1}
