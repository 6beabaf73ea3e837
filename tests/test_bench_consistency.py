"""``benchmarks/bench_consistency.py``: its NEES table over many GPS noise draws."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    sys.path.insert(0, str(REPO / "benchmarks"))
    spec = importlib.util.spec_from_file_location("bench_consistency",
                                                  REPO / "benchmarks" / "bench_consistency.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _runs(scale: float, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """40 runs of 100 frames whose errors have covariance ``scale**2`` times the stated."""
    out = []
    for _ in range(40):
        sigma = rng.uniform(0.2, 2.0, size=(100, 3))
        cov = np.einsum("ni,ij->nij", sigma**2, np.eye(3))
        out.append((scale * sigma * rng.standard_normal((100, 3)), cov))
    return out


def test_a_consistent_covariance_reads_as_consistent(bench: ModuleType) -> None:
    lines = bench.summarise(_runs(1.0, np.random.default_rng(3)))
    nees = [float(line.split("|")[3]) for line in lines if line.startswith("| ") and
            line.split("|")[1].strip()[0].isdigit()]
    assert len(nees) == 6 and all(2.6 < n < 3.4 for n in nees)  # frames 0-99 in 6 bins
    summary = lines[-1]
    assert "pooled 3-sigma coverage 0.97" in summary and "(3)" in summary


def test_a_covariance_twice_too_wide_shows(bench: ModuleType) -> None:
    summary = bench.summarise(_runs(0.5, np.random.default_rng(4)))[-1]
    mean = float(summary.split("mean NEES over all frames ")[1].split()[0])
    assert mean == pytest.approx(0.75, abs=0.05)
    assert "runs at 1.000: 1.00" in summary


@pytest.mark.kitti
def test_it_runs_on_the_shared_oxts_drives(bench: ModuleType, kitti_root: Path,
                                           tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                           ) -> None:
    assert bench.main(["--root", str(kitti_root / "raw"), "--seeds", "2", "--drives", "1",
                       "--max-records", "40", "--jobs", "1",
                       "--cache-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "2 runs; pooled 3-sigma coverage" in out and "seeds 0-1" in out
