"""Run and sweep reports on a small fake run: files, embedding, determinism, evaluate."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from odofuse.core.geometry import make_T, so3_exp
from odofuse.core.standard_metrics import standard_metrics
from odofuse.core.types import Trajectory
from odofuse.errors import ConfigError, DataFormatError, OdofuseError
from odofuse.io.trajectory_files import write_kitti_poses, write_tum
from odofuse.report import (
    THESIS_FIGURES,
    evaluate_files,
    render_run_report,
    write_run_report,
    write_sweep_report,
)
from tests.report.browser import probe, screenshot

MODELS = {"imu": 3.0, "vision": 1.0, "vision_imu": 0.3, "gps": 0.1, "vision_imu_gps": 0.05}
PLOTS = ("trajectories", "position_error", "heading_error", "error_histograms", "particle_spread")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _fake_run(n: int = 150, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    yaw = np.cumsum(rng.normal(0, 0.03, n))
    p = np.cumsum(np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(n)]), axis=0)
    R = so3_exp(np.column_stack([np.zeros(n), np.zeros(n), yaw]))
    gt = Trajectory(np.arange(n) * 0.1, make_T(R, p), "enu", "imu")
    trajs = {}
    for name, s in MODELS.items():
        T = gt.T_world_body.copy()
        T[:, :3, 3] += np.cumsum(rng.normal(0, 0.1 * s, (n, 3)), axis=0)
        T[:, :3, :3] = T[:, :3, :3] @ so3_exp(rng.normal(0, 0.01 * s, (n, 3)))
        trajs[name] = Trajectory(gt.t_s, T, "enu", "imu")
    return {
        "trajectories": trajs,
        "ground_truth": gt,
        "metrics": {k: standard_metrics(v, gt) for k, v in trajs.items()},
        "spreads": {
            "vision_imu": np.abs(rng.normal(0.5, 0.1, (n, 3))),
            "vision_imu_gps": np.abs(rng.normal(0.1, 0.01, n)),
        },
        "sigmas": {
            "vision": {"position_m": 0.04, "orientation_rad": 0.04},
            "imu": {"position_m": 0.5, "orientation_rad": 0.012},
            "gps": {"position_m": 0.04},
        },
        "title": "Fake run <test>",
        "estimator": "cascade",
    }


@pytest.fixture(scope="module")
def run_report(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("run")
    return write_run_report(out, **_fake_run())


def test_every_plot_and_report_file_exists(run_report: dict[str, Path]) -> None:
    for name in PLOTS:
        path = run_report[f"plots/{name}.png"]
        assert path.is_file() and path.read_bytes().startswith(PNG_MAGIC), name
        assert path.stat().st_size > 5000, name  # a real plot, not an empty canvas
    assert run_report["report.md"].is_file() and run_report["report.html"].is_file()


def test_html_embeds_every_png_and_is_self_contained(run_report: dict[str, Path]) -> None:
    page = run_report["report.html"].read_text()
    uris = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    embedded = {base64.b64decode(u) for u in uris}
    for name in PLOTS:
        assert run_report[f"plots/{name}.png"].read_bytes() in embedded, name
    assert not re.search(r'(src|href)="(https?:|//|file:)', page)
    assert "<link" not in page and "<script" not in page
    assert "Fake run &lt;test&gt;" in page  # the title is escaped


def test_markdown_has_thesis_tables_and_links_plots(run_report: dict[str, Path]) -> None:
    md = run_report["report.md"].read_text()
    for label in ("| IMU |", "| Vision |", "| IMU & Vision |", "| GPS |", "| IMU, Vision & GPS |"):
        assert label in md
    for v in (*THESIS_FIGURES["table6_position_rms_m"].values(), 0.012435, 0.03867):
        assert f"{v:g}" in md
    for name in PLOTS:
        assert f"(plots/{name}.png)" in md
    assert "kitti_t_err_pct" in md and "ate_se3_rmse_m" in md


def test_two_renders_are_byte_identical(tmp_path: Path) -> None:
    a = write_run_report(tmp_path / "a", **_fake_run(80, seed=3))
    b = write_run_report(tmp_path / "b", **_fake_run(80, seed=3))
    assert a.keys() == b.keys()
    for rel in a:
        assert a[rel].read_bytes() == b[rel].read_bytes(), rel


def test_render_is_pure_and_thesis_tables_optional() -> None:
    run = _fake_run(60, seed=1)
    files = render_run_report(**{**run, "thesis_tables": False})
    assert "Tables 6-7" not in files["report.md"].decode()
    assert "Standard metrics" in files["report.md"].decode()


def test_report_without_ground_truth_or_spreads(tmp_path: Path) -> None:
    run = _fake_run(40, seed=2)
    out = write_run_report(tmp_path, run["trajectories"], None, {}, {}, None, "no gt")
    assert set(out) == {"plots/trajectories.png", "report.md", "report.html"}


# --------------------------------------------------------------------------- sweep
def _sweep_table() -> pd.DataFrame:
    metrics = _fake_run(60, seed=4)["metrics"]
    rows = []
    for j, factor in enumerate((1.0, 0.5, 2.0)):
        for model, m in metrics.items():
            rows.append(
                {
                    "job": str(j),
                    "fusion.n_particles": str(100 * (j + 1)),
                    "model": model,
                    **{k: v * factor for k, v in m.items()},
                }
            )
    return pd.DataFrame(rows)


def test_sweep_report_files_ranking_and_determinism(tmp_path: Path) -> None:
    table = _sweep_table()
    a = write_sweep_report(tmp_path / "a", table, "sweep")
    b = write_sweep_report(tmp_path / "b", table, "sweep")
    assert set(a) == {"summary.csv", "summary.md", "summary.html", "ablation.png"}
    for rel in a:
        assert a[rel].read_bytes() == b[rel].read_bytes(), rel
    back = pd.read_csv(a["summary.csv"], dtype={"job": str})
    assert back.shape == table.shape
    md = a["summary.md"].read_text()
    assert "ranked by `ate_rmse_m` of model `vision_imu_gps`" in md
    first_rows = [ln for ln in md.splitlines() if ln.startswith("| ") and "job" not in ln]
    assert first_rows[0].startswith("| 1 | 200 |")  # factor 0.5: best job first
    assert first_rows[-1].startswith("| 2 | 300 |")
    page = a["summary.html"].read_text()
    assert base64.b64encode(a["ablation.png"].read_bytes()).decode() in page


def test_sweep_wide_table_and_bad_rank_column(tmp_path: Path) -> None:
    wide = pd.DataFrame({"job": ["a", "b"], "x": ["1", "2"], "ate_rmse_m": [2.0, 1.0]})
    out = write_sweep_report(tmp_path, wide, "wide")
    assert out["summary.md"].read_text().index("| b |") < out["summary.md"].read_text().index(
        "| a |"
    )
    nulls = wide.assign(kitti_t_err_pct=[None, None])  # all-None metric: numeric, not text
    md = write_sweep_report(tmp_path / "n", nulls, "nulls")["summary.md"].read_text()
    assert "| b | 2 | 1 | - |" in md
    with pytest.raises(OdofuseError, match="no column"):
        write_sweep_report(tmp_path, wide, "wide", rank_by="nope_m")


# --------------------------------------------------------------------------- evaluate
def test_evaluate_files_kitti_and_tum(tmp_path: Path) -> None:
    run = _fake_run(120, seed=5)
    gt, est = run["ground_truth"], run["trajectories"]["vision"]
    write_kitti_poses(tmp_path / "gt.txt", gt.T_world_body)
    write_kitti_poses(tmp_path / "est.txt", est.T_world_body)
    k = evaluate_files(tmp_path / "est.txt", tmp_path / "gt.txt", "kitti", align="sim3")
    m = standard_metrics(est, gt, vertical_axis=2)
    assert k["ate_se3_rmse_m"] == pytest.approx(m["ate_se3_rmse_m"], abs=1e-9)
    assert "ate_sim3_scale" in k
    write_tum(tmp_path / "gt.tum", gt)
    shifted = Trajectory(est.t_s + 0.004, est.T_world_body, est.world, est.body)
    write_tum(tmp_path / "est.tum", shifted.slice(slice(10, None)))
    t = evaluate_files(tmp_path / "est.tum", tmp_path / "gt.tum", "tum")
    assert t["n_poses"] == 110
    ref = standard_metrics(est.slice(slice(10, None)), gt.slice(slice(10, None)))
    assert t["rpe_trans_rmse_m"] == pytest.approx(ref["rpe_trans_rmse_m"], abs=1e-9)


def test_evaluate_files_errors(tmp_path: Path) -> None:
    run = _fake_run(30, seed=6)
    write_kitti_poses(tmp_path / "gt.txt", run["ground_truth"].T_world_body)
    write_kitti_poses(tmp_path / "est.txt", run["ground_truth"].T_world_body[:20])
    with pytest.raises(DataFormatError, match="associated by index"):
        evaluate_files(tmp_path / "est.txt", tmp_path / "gt.txt", "kitti")
    with pytest.raises(ConfigError, match="format"):
        evaluate_files(tmp_path / "est.txt", tmp_path / "gt.txt", "csv")  # type: ignore
    with pytest.raises(ConfigError, match="align"):
        evaluate_files(tmp_path / "est.txt", tmp_path / "gt.txt", "kitti", align="sim2")


@pytest.mark.kitti
def test_evaluate_files_on_kitti_reference(kitti_root: Path) -> None:
    m = evaluate_files(
        kitti_root / "reference/KITTI_00_ORB.txt",
        kitti_root / "odometry/dataset/poses/00.txt",
        "kitti",
    )
    assert m["kitti_t_err_pct"] == pytest.approx(0.69973371, rel=1e-6)
    assert m["ate_se3_rmse_m"] == pytest.approx(1.3034497, rel=1e-6)


# --------------------------------------------------------------------------- browser
@pytest.mark.slow
def test_report_html_renders_in_headless_chromium(
    run_report: dict[str, Path], tmp_path: Path
) -> None:
    shot = screenshot(run_report["report.html"], tmp_path / "shot.png", tmp_path, (1280, 4000))
    import matplotlib.image

    img = (matplotlib.image.imread(shot)[..., :3] * 255).astype(np.uint8)
    non_white = np.any(img < 245, axis=-1).mean()
    colours = len(np.unique(img.reshape(-1, 3)[::7], axis=0))
    assert non_white > 0.05, f"only {non_white:.1%} non-white pixels"
    assert colours > 200, f"only {colours} distinct colours"


def _swept_estimators_table() -> pd.DataFrame:
    """A ``-m fusion=joint,ekf,cascade`` sweep with long constant overrides."""
    metrics = _fake_run(60, seed=4)["metrics"]
    rows = []
    for j, (est, factor) in enumerate((("joint", 1.0), ("ekf", 1.3), ("cascade", 2.0))):
        for model, m in metrics.items():
            rows.append({
                "job": str(j),
                "paths.cache_dir": "/home/someone/projects/odometry/outputs/cache-shared",
                "dataset.synthetic.camera.image_width_px": "1226",
                "dataset.synthetic.camera.image_height_px": "370",
                "dataset.synthetic.route.n_frames": "300",
                "gps.sigma_m": "1.5",
                "fusion": est,
                "model": model,
                **{k: v * factor for k, v in m.items()},
            })
    return pd.DataFrame(rows)


def test_sweep_summary_shows_what_varies(tmp_path: Path) -> None:
    from odofuse.report.sweep_report import _label, split_overrides

    table = _swept_estimators_table()
    swept, constant = split_overrides(table)
    assert swept == ["fusion"]
    assert constant["gps.sigma_m"] == "1.5" and "paths.cache_dir" in constant
    labels = set(_label(table))
    assert labels == {"0 (fusion=joint)", "1 (fusion=ekf)", "2 (fusion=cascade)"}
    out = write_sweep_report(tmp_path, table, "sweep")
    md = out["summary.md"].read_text()
    header = next(ln for ln in md.splitlines() if ln.startswith("| job"))
    assert header.startswith("| job | fusion | model |")
    assert "cache_dir" not in header and "image_width_px" not in header
    assert md.count("paths.cache_dir") == 1  # constants listed once, above the table
    assert md.index("Same in every job") < md.index("| job")


_PROBE = """<script>
window.addEventListener('load', () => {
  const out = [];
  for (const td of document.querySelectorAll('td')) {
    const text = td.textContent.trim();
    if (['joint', 'ekf', 'cascade'].includes(text)) {
      const r = td.getBoundingClientRect();
      out.push([text, r.left, r.top, r.right, r.bottom]);
    }
  }
  const pre = document.createElement('pre');
  pre.id = 'probe';
  pre.textContent = JSON.stringify({w: window.innerWidth, h: window.innerHeight, cells: out});
  document.body.appendChild(pre);
});
</script>"""


@pytest.mark.slow
def test_sweep_summary_swept_values_on_the_first_screen(tmp_path: Path) -> None:

    page = write_sweep_report(tmp_path, _swept_estimators_table(), "sweep")["summary.html"]
    screenshot(page, tmp_path / "first_screen.png", tmp_path, (1280, 800))
    doc = probe(page, _PROBE, tmp_path, (1280, 800))
    seen = {text for text, left, top, right, bottom in doc["cells"]
            if left >= 0 and top >= 0 and right <= doc["w"] and bottom <= doc["h"]}
    # every swept value has a cell within the first 1280x800 screen
    assert seen == {"joint", "ekf", "cascade"}, doc


# ------------------------------------------------------------------- what ran, on the page
def _render(sensors: list[str], estimator: str | None) -> dict[str, bytes]:
    from types import SimpleNamespace

    from odofuse.report.run_report import render_report

    run = _fake_run(60, seed=7)
    artefact = {"trajectories": run["trajectories"], "ground_truth": run["ground_truth"],
                "models": run["metrics"], "spreads": run["spreads"], "info": {}}
    sigmas = {"gps": SimpleNamespace(position_m=1.5, orientation_rad=None)}
    cfg = {"report": {}, "sensors": {"name": "vision_imu_gps", "use": sensors},
           "experiment": {"name": "default"}, "fusion.estimator": estimator}
    return render_report("kitti_raw/2011_09_26_drive_0005", artefact, sigmas, cfg)


def test_run_title_names_the_sensors_that_ran() -> None:
    md = _render(["gps", "imu"], "joint")["report.md"].decode()
    assert md.splitlines()[0] == ("# odofuse: kitti_raw/2011_09_26_drive_0005, sensors imu + gps,"
                                  " fusion joint, experiment default")
    one = _render(["gps"], "joint")["report.md"].decode().splitlines()[0]
    assert one.endswith("sensors gps, experiment default")  # nothing fused: no estimator


@pytest.mark.parametrize(("estimator", "plot", "title"), [
    ("cascade", "particle_spread", "Particle cloud"),
    ("joint", "position_std", "Kalman filter"),
    ("ekf", "position_std", "Kalman filter"),
    ("gtsam", None, None),  # a batch solution: no spread of its own
    (None, None, None),
])
def test_spread_plot_only_for_the_estimator_it_describes(estimator: str | None,
                                                         plot: str | None,
                                                         title: str | None) -> None:
    files = _render(["vision", "imu", "gps"], estimator)
    spread_plots = {p for p in files if p in ("plots/particle_spread.png",
                                              "plots/position_std.png")}
    assert spread_plots == ({f"plots/{plot}.png"} if plot else set())
    page = files["report.html"].decode() + files["report.md"].decode()
    assert ("particle cloud" in page.lower()) == (estimator == "cascade")
    if title:
        assert title.lower() in page.lower()


def test_a_filters_causal_spread_is_not_drawn_twice() -> None:
    from odofuse.report.run_report import _spreads_to_plot

    s = np.linspace(1.0, 2.0, 10)
    same = _spreads_to_plot({"imu_gps": s, "imu_gps.causal": s.copy()})
    assert list(same) == ["imu_gps"]
    other = _spreads_to_plot({"imu_gps": s, "imu_gps.causal": 2 * s})
    assert list(other) == ["imu_gps", "imu_gps.causal"]


def _imu_gps_sweep(sensors: tuple[str, ...] = ("imu_gps",) * 3) -> pd.DataFrame:
    """Three jobs; by GPS alone job 0 is best, by the fused imu_gps job 1, then 2, then 0."""
    gps, fused = (1.0, 2.0, 3.0), (0.9, 0.1, 0.5)
    rows = []
    for j, s in enumerate(sensors):
        figures = {"gps": gps[j], "imu": 5.0 + j, "imu_gps": fused[j],
                   "imu_gps.causal": 2 * fused[j]}
        models = [m for m in figures if set(m.split(".")[0].split("_")) <= set(s.split("_"))]
        rows += [{"job": str(j), "sensors": s, "gps.sigma_m": str(1.0 + j), "model": m,
                  "ate_rmse_m": figures[m]} for m in models]
    return pd.DataFrame(rows)


def test_imu_gps_sweep_is_ranked_by_the_fused_model_and_titled_by_its_sensors(
        tmp_path: Path) -> None:
    out = write_sweep_report(tmp_path / "sweep", _imu_gps_sweep())
    md = out["summary.md"].read_text()
    assert md.startswith("# odofuse sweep: 3 jobs, sensors imu + gps\n")
    assert "ranked by `ate_rmse_m` of model `imu_gps` (fused)" in md
    jobs = [ln.split("|")[1].strip() for ln in md.splitlines()
            if ln.startswith("| ") and "| imu_gps |" in ln]
    assert jobs == ["1", "2", "0"]
    assert "<title>odofuse sweep: 3 jobs, sensors imu + gps</title>" in (
        out["summary.html"].read_text())


def test_sensor_set_sweep_ranks_each_job_by_its_fullest_model() -> None:
    from odofuse.report.sweep_report import rank_jobs, sweep_title

    table = _imu_gps_sweep(("imu", "gps", "imu_gps"))
    assert sweep_title(table) == "odofuse sweep: 3 jobs, sensors imu / gps / imu + gps"
    ranked, metric, used = rank_jobs(table)
    assert used == "imu, gps, imu_gps"
    # imu_gps 0.5 (job 2) < gps 2.0 (job 1) < imu 5.0 (job 0)
    assert list(dict.fromkeys(ranked["job"])) == ["2", "1", "0"]
    _, _, named = rank_jobs(table, model="gps")
    assert named == "gps"


def test_pipeline_report_of_an_imu_gps_joint_run(tmp_path: Path) -> None:
    """A real (tiny synthetic) run with ``sensors.use=[imu,gps]`` under the default sensor
    set's name and the joint filter: its page says imu + gps and shows the Kalman filter's
    position std, no particle cloud; ``mode=report`` rebuilds the same page."""
    from odofuse.pipeline.app import rebuild_report, run_and_write
    from tests.pipeline.conftest import compose_plain

    plain = compose_plain(tmp_path / "out", ["sensors.use=[imu,gps]", "fusion=joint"])
    run = tmp_path / "run"
    run_and_write(plain, run)
    md = (run / "report.md").read_text()
    title = md.splitlines()[0]
    assert "sensors imu + gps, fusion joint" in title and "vision" not in title
    assert (run / "plots" / "position_std.png").is_file()
    assert not (run / "plots" / "particle_spread.png").exists()
    (run / "report.md").unlink()
    rebuild_report({**plain, "report": {**plain["report"], "run_dir": str(run)}})
    assert (run / "report.md").read_text() == md


def test_sweep_where_every_job_failed_lists_the_reasons() -> None:
    from odofuse.report.sweep_report import render_sweep_report

    table = pd.DataFrame([{"job": str(j), "dataset.drive": f"2011_09_28/{j:04d}",
                           "status": "failed", "error": f"reason {j}"} for j in range(3)])
    files = render_sweep_report(table)
    assert set(files) == {"summary.csv", "summary.md", "summary.html"}
    md = files["summary.md"].decode()
    assert "Every job failed." in md
    for j in range(3):
        assert f"- job {j} (dataset.drive=2011_09_28/{j:04d}): reason {j}\n" in md
