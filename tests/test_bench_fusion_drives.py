"""``benchmarks/bench_fusion_drives.py``: its fusion checks and its per-drive table."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import pytest

from tests.conftest import load_benchmark
from tests.test_readme import TINY_SYNTHETIC

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    return load_benchmark("bench_fusion_drives")


@pytest.fixture(scope="module")
def fc(bench: ModuleType) -> ModuleType:
    """``benchmarks/fusion_checks.py``, as the benchmark imports it."""
    return bench.fc


def _models(**ate: float) -> dict[str, dict[str, float | None]]:
    return {m: {"ate_rmse_m": a, "kitti_t_err_pct": None, "heading_end_error_deg": 1.0}
            for m, a in ate.items()}


def test_checks_compare_against_the_better_of_the_parts(fc: ModuleType) -> None:
    """vision_imu passes the ATE check only when no worse than the better of vision and imu;
    a null figure (t_err) and a missing model (imu_gps) make a check n/a (None)."""
    ok = fc.checks(_models(vision=0.5, imu=0.4, gps=3.0, vision_imu=0.4, vision_imu_gps=0.3))
    assert ok["VI<=min(V,I) ATE"] is True
    assert ok["VI<=min(V,I) t_err"] is None
    assert ok["VI<=min(V,I) heading"] is True  # equal heading errors: no worse
    assert ok["VIG<=min(IG,G) ATE"] is None  # no imu_gps model
    worse = fc.checks(_models(vision=0.5, imu=0.4, gps=3.0, imu_gps=0.2, vision_imu=0.45,
                                 vision_imu_gps=0.3))
    assert worse["VI<=min(V,I) ATE"] is False
    assert worse["VIG<=min(IG,G) ATE"] is False
    table = fc.checks_table({"d": {"checks": ok}, "e": {"checks": worse}})
    assert table.splitlines()[-1].endswith(" 5/7 |")


def test_causal_checks_compare_the_causal_tracks(fc: ModuleType) -> None:
    """On the causal rows a fused model's causal track is checked against the sensors
    alone (one track each) and against the other fused models' causal tracks."""
    models = _models(vision=0.5, imu=0.4, gps=3.0, imu_gps=0.2, vision_imu=0.3,
                     vision_imu_gps=0.1)
    models.update(_models(**{"vision_imu.causal": 0.45, "imu_gps.causal": 0.6,
                             "vision_imu_gps.causal": 0.5}))
    smoothed, causal = fc.checks(models), fc.checks(models, causal=True)
    assert smoothed["VI<=min(V,I) ATE"] is True and causal["VI<=min(V,I) ATE"] is False
    assert smoothed["VIG<=min(IG,G) ATE"] is True
    assert causal["VIG<=min(IG,G) ATE"] is True  # 0.5 against imu_gps.causal's 0.6


def test_targets_are_item_1_s_ratios_on_their_drives(fc: ModuleType) -> None:
    """Drive 0039's vision+IMU t_err against 0.85x vision's, 0001's heading against 2x IMU
    alone's, smoothed and causal; other drives have none; a missing figure is n/a."""
    def models(vi: float, vi_causal: float | None, vision: float) -> dict[str, dict]:
        return {"vision_imu": {"kitti_t_err_pct": vi},
                "vision_imu.causal": {"kitti_t_err_pct": vi_causal},
                "vision": {"kitti_t_err_pct": vision}}

    t = fc.target_checks("raw0039", models(0.4, None, 0.5))
    assert t["VI t_err <= 0.85 x vision"] == {"ratio": pytest.approx(0.8), "pass": True}
    assert t["VI t_err <= 0.85 x vision (causal)"]["pass"] is None
    assert fc.target_checks("raw0039", models(0.45, 0.6, 0.5))[
        "VI t_err <= 0.85 x vision"]["pass"] is False
    heading = {"vision_imu": {"heading_end_error_deg": 0.19},
               "vision_imu.causal": {"heading_end_error_deg": 0.25},
               "imu": {"heading_end_error_deg": 0.1}}
    h = fc.target_checks("raw0001", heading)
    assert h["VI heading <= 2 x IMU alone"]["pass"] is True
    assert h["VI heading <= 2 x IMU alone (causal)"]["pass"] is False
    assert fc.target_checks("kitti06", heading) == {}
    table = fc.targets_table({"raw0001": {"targets": h}}).splitlines()
    assert table[2] == "| raw0001 | VI heading <= 2 x IMU alone | 1.90 | PASS |"
    assert table[-1] == "| **all** | | | 1/2 |"


def test_coverage_checks_want_the_causal_tracks_neither_over_nor_under_confident(
        fc: ModuleType) -> None:
    """Issue 27 item 5: a causal GPS-fused track passes with a 3-sigma coverage in
    [0.95, 0.999]; 1.000 (uselessly wide, or too few frames) and 0.9 fail; no figure is n/a."""
    def models(ig: float | None, vig: float | None) -> dict[str, dict[str, float | None]]:
        return {"imu_gps.causal": {"pos_3sigma_coverage": ig},
                "vision_imu_gps.causal": {"pos_3sigma_coverage": vig}}

    assert fc.coverage_checks(models(0.97, 0.999)) == {
        "imu_gps.causal": True, "vision_imu_gps.causal": True}
    assert fc.coverage_checks(models(1.0, 0.9)) == {
        "imu_gps.causal": False, "vision_imu_gps.causal": False}
    assert fc.coverage_checks(models(0.95, None))["vision_imu_gps.causal"] is None
    results = {"a": {"models": models(0.97, 1.0), "coverage": fc.coverage_checks(
        models(0.97, 1.0))}, "b": {"models": models(0.96, None), "coverage":
        fc.coverage_checks(models(0.96, None))}}
    table = fc.coverage_table(results).splitlines()
    assert table[2] == "| a | 0.970 PASS | 1.000 FAIL | 1/2 |"
    assert table[3] == "| b | 0.960 PASS | n/a | 1/1 |"
    assert table[-1].endswith(" 2/3 |")


def test_nees_verdicts_weigh_the_mean_nees_by_the_drive_s_effective_frames(
        fc: ModuleType) -> None:
    """A mean NEES of 1.6 is too wide over 16 effective frames and consistent over 3; 45
    over 1.3 frames is overconfident; a model without the figures is n/a. The table gives
    the 95 % interval and the chance that a consistent filter shows a coverage of 1.000,
    and counts each verdict."""
    models = {"imu_gps.causal": {"nees_pos_mean": 1.6, "nees_pos_n_eff": 16.0,
                                 "pos_3sigma_coverage": 1.0},
              "vision_imu_gps.causal": {"nees_pos_mean": 45.0, "nees_pos_n_eff": 1.3,
                                        "pos_3sigma_coverage": 0.13}}
    assert fc.nees_verdicts(models) == {"imu_gps.causal": "too wide",
                                           "vision_imu_gps.causal": "overconfident"}
    short = {"imu_gps.causal": {"nees_pos_mean": 1.6, "nees_pos_n_eff": 3.0}}
    assert fc.nees_verdicts(short) == {"imu_gps.causal": "consistent",
                                          "vision_imu_gps.causal": "n/a"}
    table = fc.nees_table({"a": {"models": models, "nees": fc.nees_verdicts(models)},
                              "b": {"models": short, "nees": fc.nees_verdicts(short)}})
    lines = table.splitlines()
    assert lines[2] == "| a | imu_gps.causal | 1.000 | 1.60 | 16.0 | 1.92-4.31 | 0.62 | too wide |"
    assert len(lines) == 7  # header, rule, three rows, a blank line, the counts
    assert lines[-1] == "consistent: 1, overconfident: 1, too wide: 1"


def test_a_tiny_synthetic_drive_gets_every_model_and_its_table(
        bench: ModuleType, fc: ModuleType, tmp_path: Path) -> None:
    """On the tiny synthetic drive the vision_imu_gps run and its sensors=imu_gps companion
    give every model, smoothed and causal, each with an ATE and an end heading error, and the
    table has one row per model in the benchmark's order."""
    drive = next(d for d in bench.DRIVES if d.name == "synthetic")
    res = bench.run_drive(drive, tmp_path, tmp_path / "cache", tmp_path / "out",
                          TINY_SYNTHETIC, quick=False)
    assert set(bench.MODELS) <= set(res["models"])
    assert res["note"] == ""  # both runs drew the same GPS fixes
    # the default drive's custom IMU names no grade: the filter's own figure, said so
    # and its rates, instantaneous, the trapezoid at the custom IMU's density (decision 0035)
    assert res["imu"] == ("IMU grade: not named; the gyro's yaw bias prior with VO: 0.001 "
                          "rad/s (fusion.joint.vo.init_gyro_bias_sigma_radps); its end-sample "
                          "weight 0.5 (imu_rates instantaneous) and noise density 0.00032 "
                          "rad/s/sqrt(Hz) (the dataset's gyro records)")
    printed = bench.report({"synthetic": res}, [], quick=False)
    assert res["imu"] in printed
    # the heading std that the drive's 40 fixes give a track of exact shape, printed
    assert res["floor"]["n_fixes"] == 40 and 0 < res["floor"]["heading_sigma_deg"] < 90
    assert bench.floor_line(res["floor"], res["models"]) in printed
    assert "GPS heading floor: " in printed
    for m in bench.MODELS:
        assert fc.figure(res["models"], m, "ate_rmse_m") > 0, m
        assert fc.figure(res["models"], m, "heading_end_error_deg") >= 0, m
    rows = bench.drive_table(res["models"]).splitlines()[2:]
    assert [r.split(" | ")[0].strip("| ") for r in rows] == list(bench.MODELS)
    assert set(res["checks"]) == set(res["checks_causal"]) == {c for c, *_ in fc.CHECKS}
    assert set(res["coverage"]) == set(fc.COVERAGE_MODELS)
    assert res["targets"] == {}  # item 1's named figures are on other drives


def test_the_calibration_error_drive_hands_vo_a_rig_s_errors(bench: ModuleType,
                                                              tmp_path: Path) -> None:
    """``synthetic_calib`` is ``synthetic_long`` with the written calibration off as a real
    rig's is, and ``--quick`` shortens it as it does ``synthetic_long``."""
    drive = next(d for d in bench.DRIVES if d.name == "synthetic_calib")
    cfg = bench.compose(drive.words(tmp_path), tmp_path / "cache", tmp_path / "out")
    long = bench.compose(next(d for d in bench.DRIVES if d.name == "synthetic_long")
                         .words(tmp_path), tmp_path / "cache", tmp_path / "out")
    err = cfg["dataset"]["synthetic"]["calib_error"]
    assert (err["baseline_pct"], err["principal_px"], err["cam_imu_deg"]) == (0.3, 1.0, 0.1)
    assert long["dataset"]["synthetic"]["calib_error"]["baseline_pct"] == 0.0
    assert cfg["dataset"]["synthetic"]["route"] == long["dataset"]["synthetic"]["route"]
    assert {"synthetic_long", "synthetic_calib"} == set(bench.LONG_DRIVES)
