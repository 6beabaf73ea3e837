"""``benchmarks/bench_fusion_draws.py``: the fusion checks over draws of the GPS noise."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import pytest

from tests.conftest import load_benchmark
from tests.test_readme import TINY_SYNTHETIC

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    return load_benchmark("bench_fusion_draws")


def test_passes_count_the_draws_that_decide_a_check(bench: ModuleType) -> None:
    runs = [{"c": {"a": True, "b": None, "n": None}}, {"c": {"a": False, "b": True, "n": None}},
            {"c": {"a": True, "b": False, "n": None}}]
    assert bench.passes(runs, "c") == {"a": "2/3", "b": "1/2"}  # "n": n/a in every draw
    assert bench.summary([1.0, None, 3.0, float("nan")]) == (2.0, 1.0)
    assert bench.summary([None]) is None


def test_the_tiny_synthetic_drive_over_two_draws(bench: ModuleType, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Two draws of the tiny synthetic drive: the GPS-fused models change with the draw,
    vision alone does not, every check is counted over both draws, and the floor is the
    bound over the run's fixes at the simulated sigma."""
    out = tmp_path / "draws.json"
    args = ["--drives", "synthetic", "--draws", "2", "--data", str(tmp_path),
            "--cache", str(tmp_path / "cache"), "--json", str(out)]
    for w in TINY_SYNTHETIC:
        args += ["--set", w]
    assert bench.main(args) == 0
    res = json.loads(out.read_text())["drives"]["synthetic"]
    assert res["models"]["vision"]["ate_rmse_m"][1] == 0.0
    assert res["models"]["imu_gps"]["ate_rmse_m"][1] > 0.0
    assert all(v.endswith("/2") for v in res["checks"].values())
    assert set(res["checks_causal"]) <= {c[0] for c in bench.fc.CHECKS}
    floor = res["floor"]
    assert floor["n_fixes"] == 40 and floor["gps_sigma_m"] > 0
    assert 0 < floor["heading_sigma_deg"] < 90
    assert 0 <= floor["exact_track_within_vision_imu"] <= 1
    printed = capsys.readouterr().out
    assert "## the heading GPS can give" in printed and "| synthetic | 40 |" in printed


def test_a_seed_override_is_refused(bench: ModuleType) -> None:
    with pytest.raises(SystemExit):
        bench.main(["--set", "seed=3"])
    with pytest.raises(SystemExit):
        bench.main(["--draws", "0"])
