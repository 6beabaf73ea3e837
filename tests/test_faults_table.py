"""``benchmarks/faults_table.py`` tabulates a fault sweep against its clean job."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from tests.test_readme import TINY_SYNTHETIC

REPO = Path(__file__).resolve().parents[1]


def test_fault_table_puts_each_window_beside_the_clean_run(tmp_path: Path) -> None:
    """A 2-job sweep (no fault, a 1-3 s GPS outage) on the tiny drive: the outage job's row
    gives its window and, beside its own errors, the clean job's over the same window, which
    the table recomputes from the written trajectories only where that recomputation gives
    the outage job's own ``metrics.json`` figures back."""
    sweep = tmp_path / "sweep"
    res = subprocess.run(
        [sys.executable, "-m", "odofuse", "-m", "sensors=imu_gps",
         "faults.gps.outages_s=[],[[1,3]]", f"hydra.sweep.dir={sweep}",
         f"paths.cache_dir={tmp_path / 'cache'}", "runtime.progress=false", *TINY_SYNTHETIC],
        cwd=REPO, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    res = subprocess.run([sys.executable, str(REPO / "benchmarks" / "faults_table.py"),
                          str(sweep)], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (sweep / "faults.md").read_text() == res.stdout
    rows = [r for r in res.stdout.splitlines() if r.startswith("| imu_gps | none | imu_gps |")]
    assert len(rows) == 1, res.stdout
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[3] == "[1, 3] s"
    during = re.fullmatch(r"(\d+\.\d\d) \((\d+\.\d\d)\)", cells[4])
    assert during, cells[4]  # the clean figure is shown: the recomputation matched
