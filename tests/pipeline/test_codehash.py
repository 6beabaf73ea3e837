"""Cache keys follow the code: a step's key covers the odofuse code it runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from odofuse.errors import CacheError
from odofuse.pipeline import runner
from odofuse.pipeline.cache import Cache, canonical_json, step_key
from odofuse.pipeline.codehash import library_versions, module_closure, step_code_fingerprint
from odofuse.pipeline.dag import load_dag
from tests.pipeline.conftest import TINY

REPO = Path(__file__).resolve().parents[2]


def test_closures_follow_imports() -> None:
    fusion = module_closure("odofuse.fusion")
    assert {"odofuse.fusion.joint", "odofuse.fusion.cascade", "odofuse.core.geometry"} <= fusion
    assert "odofuse.fusion.joint" not in module_closure("odofuse.core.gnss")
    assert "cv2" in library_versions(module_closure("odofuse.vision.vo"))
    assert "cv2" not in library_versions(module_closure("odofuse.fusion"))
    assert "filterpy" in library_versions(module_closure("odofuse.fusion"))
    # the particle filter's lazily imported compiled kernels: their version (or "absent")
    assert "numba" in library_versions(module_closure("odofuse.fusion.pf"))
    assert "numba" not in library_versions(module_closure("odofuse.vision.vo"))


def test_fingerprints_are_per_step_and_stable() -> None:
    dag = load_dag()
    prints = {n: step_code_fingerprint(s.fn) for n, s in dag.steps.items()}
    assert len(set(prints.values())) == len(prints)  # every step's code differs
    step_code_fingerprint.cache_clear()
    assert prints == {n: step_code_fingerprint(s.fn) for n, s in dag.steps.items()}


def test_code_fingerprints_are_stored_once_and_read_back(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """A process with unchanged code reads the fingerprints instead of parsing the sources;
    the stored ones are the computed ones (an edit changes the key: the test below)."""
    fns = [s.fn for s in load_dag().steps.values()]
    expected = {fn: step_code_fingerprint(fn) for fn in fns}
    cache = Cache(tmp_path / "cache")
    assert runner.code_fingerprints(cache, fns, store=False) == expected
    assert not (tmp_path / "cache" / runner.CODE_STEP).exists()  # read-only: nothing stored
    assert runner.code_fingerprints(cache, fns) == expected
    assert len(list((tmp_path / "cache" / runner.CODE_STEP).glob("*/*/manifest.json"))) == 1

    def parse_again(fn: str) -> str:
        raise AssertionError(f"parsed {fn} again")

    monkeypatch.setattr(runner, "step_code_fingerprint", parse_again)
    assert runner.code_fingerprints(cache, reversed(fns)) == expected
    with pytest.raises(AssertionError, match="parsed"):  # another set of functions, another key
        runner.code_fingerprints(cache, fns[:2])


def test_key_covers_code_and_refuses_unknown_objects() -> None:
    a = step_key("vo", 1, {"vo": {}}, {}, "fp", "code-a")
    assert a != step_key("vo", 1, {"vo": {}}, {}, "fp", "code-b")
    with pytest.raises(CacheError, match="Path"):
        canonical_json({"root": Path("/tmp")})
    with pytest.raises(CacheError, match="set"):
        canonical_json({"sensors": {"imu"}})
    with pytest.raises(CacheError):
        canonical_json({"x": float("nan")})


def _run(copy: Path, run_dir: Path, cache: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(copy), "CI": "1"}
    res = subprocess.run(
        [sys.executable, "-m", "odofuse", *TINY, "sensors=imu_gps", f"hydra.run.dir={run_dir}",
         f"paths.cache_dir={cache}"], cwd=copy, env=env, capture_output=True, text=True,
        timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return {r["step"]: r["cache"] for r in json.loads((run_dir / "steps.json").read_text())}


def test_editing_a_module_reruns_its_step_and_dependants_only(tmp_path: Path) -> None:
    copy = tmp_path / "src"
    for name in ("odofuse", "conf", "pipelines"):
        shutil.copytree(REPO / name, copy / name,
                        ignore=shutil.ignore_patterns("__pycache__"))
    where = subprocess.run([sys.executable, "-c", "import odofuse; print(odofuse.__file__)"],
                           env={**os.environ, "PYTHONPATH": str(copy)}, cwd=copy,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where).is_relative_to(copy), where
    cache = tmp_path / "cache"
    first = _run(copy, tmp_path / "r1", cache)
    assert first["fusion"] == "miss"
    again = _run(copy, tmp_path / "r2", cache)
    assert {s: c for s, c in again.items() if c != "uncached"} == {
        s: "hit" for s, c in again.items() if c != "uncached"}
    joint = copy / "odofuse" / "fusion" / "joint" / "run.py"
    joint.write_text(joint.read_text() + "\n_EDITED_FOR_A_TEST = 1\n")
    edited = _run(copy, tmp_path / "r3", cache)
    assert {s: edited[s] for s in ("gps", "imu", "calibration")} == dict.fromkeys(
        ("gps", "imu", "calibration"), "hit")
    assert {s: edited[s] for s in ("fusion", "metrics", "report")} == dict.fromkeys(
        ("fusion", "metrics", "report"), "miss")


def test_thread_counts_are_not_in_the_keys_of_dataset_and_vo() -> None:
    """How many threads render a drive or compute VO features changes no content."""
    dag = load_dag()
    for name, extra in (("dataset", {"paths.cache_dir": "/c"}),
                        ("vo", {"depth": {"method": "sgbm"}, "faults.vision": {}})):
        spec = dag.steps[name]
        assert "runtime.threads" in spec.config
        subs = [{name: {"x": 1}, **extra, "runtime.threads": n} for n in (1, 2)]
        assert spec.key_config(subs[0]) == spec.key_config(subs[1])
        assert spec.key_config(subs[0]) != spec.key_config({**subs[0], name: {"x": 2}})
