"""A sweep over drives: the page's per-drive table, ranking, fraction-under-error figure,
failed drives, and its first screen in headless Chromium."""

from __future__ import annotations

import html as html_lib
import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from odofuse.report.drive_report import drive_table, ranked_drive_table, write_drive_summary
from odofuse.report.sweep_report import (
    FRACTION_PNG,
    render_sweep_report,
    sweep_title,
    write_sweep_report,
)
from tests.report.browser import probe, screenshot

MODELS = ("gps", "imu", "imu_gps", "imu_gps.causal")


def _drive_sweep(n: int = 53, seed: int = 0, failed: dict[int, str] | None = None,
                 extra: dict[str, str] | None = None) -> pd.DataFrame:
    """The long table of an ``odofuse-drives sensors=imu_gps`` sweep over ``n`` drives
    (``failed``: job number -> reason, as a failed job's one row)."""
    rng = np.random.default_rng(seed)
    failed = failed or {}
    rows = []
    for j in range(n):
        base = {"job": str(j), "dataset": "kitti_raw", "dataset.root": "/data/raw",
                "sensors": "imu_gps", "dataset.drive": f"2011_09_28/{j + 1:04d}",
                **(extra or {})}
        if j in failed:
            rows.append({**base, "status": "failed", "error": failed[j]})
            continue
        gps = rng.uniform(1.5, 3.0)
        fused = gps * rng.uniform(0.05, 1.3)
        figures = {"gps": gps, "imu": rng.uniform(0.3, 30.0), "imu_gps": fused,
                   "imu_gps.causal": fused * rng.uniform(1.2, 3.0)}
        for model in MODELS:
            rows.append({**base, **({"status": "ok"} if failed else {}), "model": model,
                         "position_rms_2d_m": figures[model],
                         "ate_rmse_m": figures[model] * 1.1,
                         "n_smoother_passes": 1.0 if model == "imu_gps" else 0.0})
    table = pd.DataFrame(rows)
    if failed:  # the status columns last, as the sweep table has them
        table = table[[c for c in table.columns if c not in ("status", "error")]
                      + ["status", "error"]]
    return table


def _page_rows(md: str) -> list[list[str]]:
    """The per-drive table's rows (cells) from ``summary.md``/``drives.md``."""
    block = md[md.index("| dataset.drive | imu_gps |"):].split("\n\n")[0]
    lines = block.splitlines()[2:]
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]


def test_drive_page_ranks_by_the_fused_model_and_replaces_the_chart() -> None:
    table = _drive_sweep()
    files = render_sweep_report(table)
    assert FRACTION_PNG in files and "ablation.png" not in files
    md = files["summary.md"].decode()
    assert md.startswith("# odofuse drives: 53 kitti_raw drives, sensors imu + gps\n")
    assert "ranked by `position_rms_2d_m` of `imu_gps` (fused, smoothed)" in md
    rows = _page_rows(md)
    drives = [r for r in rows if r[0].startswith("2011")]
    assert len(drives) == 53 and [r[0] for r in rows[53:]] == ["median", "worst",
                                                                 "worse than gps"]
    fused = table[table["model"] == "imu_gps"].set_index("dataset.drive")["position_rms_2d_m"]
    assert [r[0] for r in drives] == list(fused.sort_values().index)
    # the headline counts the drives where the fused figure beats GPS alone's
    gps = table[table["model"] == "gps"].set_index("dataset.drive")["position_rms_2d_m"]
    assert f"better than GPS alone on {int((fused < gps).sum())} of 53 drives" in md
    page = files["summary.html"].decode()
    assert "<details>" in page and "Ablation" not in page


def test_fraction_figure_is_one_screen_high_for_many_drives() -> None:
    import matplotlib.image

    for n in (8, 53, 200):
        png = render_sweep_report(_drive_sweep(n, seed=n))[FRACTION_PNG]
        height, width = matplotlib.image.imread(io.BytesIO(png)).shape[:2]
        assert (width, height) == (900, 310), n


def test_fraction_curves_fused_causal_and_gps_alone() -> None:
    from odofuse.report.drive_report import _curves

    drives = drive_table(_drive_sweep(20, seed=3, failed={4: "boom"}))
    curves, styles, n = _curves(drives, "imu_gps", smoothed=True)
    assert list(curves) == ["imu_gps (fused, smoothed)", "imu_gps.causal (causal)",
                            "gps (GPS alone)"]
    assert n == 20  # the failed drive counts, as a drive without the figure
    assert np.isnan(curves["imu_gps (fused, smoothed)"]).sum() == 1
    # a second setting: its fused and causal curves, GPS alone drawn once where it is the same
    two = pd.concat([_drive_sweep(6, seed=5, extra={"fusion": "joint"}),
                     _drive_sweep(6, seed=5, extra={"fusion": "ekf"})])
    two["job"] = [f"{j}{f}" for j, f in zip(two["job"], two["fusion"])]
    curves, _, n = _curves(drive_table(two), "imu_gps", smoothed=False)
    assert n == 6 and list(curves) == [
        "imu_gps (fused), fusion=joint", "imu_gps.causal (causal), fusion=joint",
        "gps (GPS alone)", "imu_gps (fused), fusion=ekf", "imu_gps.causal (causal), fusion=ekf"]
    sigmas = pd.concat([_drive_sweep(6, seed=5, extra={"gps.sigma_m": "1.0"}),
                        _drive_sweep(6, seed=6, extra={"gps.sigma_m": "3.0"})])
    sigmas["job"] = [f"{j}{s}" for j, s in zip(sigmas["job"], sigmas["gps.sigma_m"])]
    curves, _, _ = _curves(drive_table(sigmas), "imu_gps", smoothed=False)
    assert [c for c in curves if c.startswith("gps")] == [
        "gps (GPS alone), gps.sigma_m=1.0", "gps (GPS alone), gps.sigma_m=3.0"]
    assert sweep_title(two) == "odofuse drives: 6 kitti_raw drives, 12 jobs, sensors imu + gps"


def test_failed_drive_has_its_row_and_line(tmp_path: Path) -> None:
    reason = "oxts/data/0000000007.txt: line 1 has 29 values, expected 30"
    table = _drive_sweep(6, seed=1, failed={2: reason})
    out = write_sweep_report(tmp_path, table)
    out.update(write_drive_summary(tmp_path, table))
    back = pd.read_csv(out["summary.csv"], dtype={"job": str})
    assert len(back) == len(table) and (back["status"] == "failed").sum() == 1
    for name in ("summary.md", "drives.md"):
        rows = _page_rows(out[name].read_text())
        labels = [r[0] for r in rows]
        assert labels.index("2011_09_28/0003") == 5, name  # after the 5 that ran
        assert rows[5][-1] == reason and labels[6:] == ["median", "worst", "worse than gps"]
    md = out["summary.md"].read_text()
    assert "1 failed" in md
    assert f"- job 2 (dataset.drive=2011_09_28/0003): {reason}" in md
    assert html_lib.escape(reason) in out["summary.html"].read_text()
    drives = pd.read_csv(out["drives.csv"], index_col=0)
    ran = table[(table["model"] == "imu_gps")]["position_rms_2d_m"]
    assert drives.at["median", "imu_gps"] == pytest.approx(ran.median())


def test_ranked_drive_table_keeps_each_setting_together() -> None:
    two = pd.concat([_drive_sweep(4, seed=7, extra={"fusion": "joint"}),
                     _drive_sweep(4, seed=8, extra={"fusion": "ekf"})])
    two["job"] = [f"{j}{f}" for j, f in zip(two["job"], two["fusion"])]
    ranked = ranked_drive_table(drive_table(two))
    assert list(ranked.columns[:5]) == ["setting", "imu_gps", "imu_gps.causal", "gps",
                                        "imu_gps/gps"]
    for setting in ("fusion=joint", "fusion=ekf"):
        block = ranked[ranked["setting"] == setting]
        assert list(block.index[-3:]) == ["median", "worst", "worse than gps"]
        assert block["imu_gps"].iloc[:4].is_monotonic_increasing


_PROBE = """<script>
window.addEventListener('load', () => {
  const box = e => { const r = e.getBoundingClientRect();
                     return [r.left, r.top, r.right, r.bottom]; };
  const rows = [...document.querySelectorAll('table')[0].querySelectorAll('tr')];
  const pre = document.createElement('pre');
  pre.id = 'probe';
  pre.textContent = JSON.stringify({w: window.innerWidth, h: window.innerHeight,
    title: document.querySelector('h1').textContent,
    figure: box(document.querySelector('figure img')),
    header: [rows[0].textContent, box(rows[0])], first: [rows[1].textContent, box(rows[1])]});
  document.body.appendChild(pre);
});
</script>"""


@pytest.mark.slow
def test_drive_page_first_screen_in_headless_chromium(tmp_path: Path) -> None:
    table = _drive_sweep()
    page = write_sweep_report(tmp_path, table)["summary.html"]
    shot = screenshot(page, tmp_path / "first_screen.png", tmp_path, (1280, 800))
    import matplotlib.image

    img = (matplotlib.image.imread(shot)[..., :3] * 255).astype(np.uint8)
    assert np.any(img < 245, axis=-1).mean() > 0.05
    doc = probe(page, _PROBE, tmp_path, (1280, 800))

    def inside(b: list[float]) -> bool:
        return b[0] >= 0 and b[1] >= 0 and b[2] <= doc["w"] and b[3] <= doc["h"]

    assert doc["title"] == "odofuse drives: 53 kitti_raw drives, sensors imu + gps"
    # the whole figure, the table's header and its best drive are on the first 1280x800 screen
    assert inside(doc["figure"]), doc
    assert doc["header"][0].startswith("dataset.drive") and inside(doc["header"][1]), doc
    fused = table[table["model"] == "imu_gps"]
    best = fused.loc[fused["position_rms_2d_m"].idxmin(), "dataset.drive"]
    assert doc["first"][0].startswith(best) and inside(doc["first"][1]), doc
