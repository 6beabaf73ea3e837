"""``models.<m>.init_gps_s``: the seconds of GPS fixes each model used, and the report's
line where the models without GPS had the fixes of the whole drive."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from odofuse.pipeline.app import run_and_write
from odofuse.report.notes import causal_start_note, init_gps_note
from tests.pipeline.conftest import compose_plain


def test_models_without_gps_use_at_most_the_window_and_a_short_drive_says_so(
        shared_cache: Path, tmp_path: Path) -> None:
    """The tiny drive (6 s): IMU alone and vision+IMU used the first ``imu.align_window_s``
    (5 s) of the fixes, vision none, the models with GPS all of them. With a window longer
    than the drive they had every fix, and the report says so; it says so of the causal
    all-three track, whose start takes the 5 s after its first course, from the start."""
    run_and_write(compose_plain(shared_cache, ["sensors=vision_imu_gps"]), tmp_path / "a")
    doc = json.loads((tmp_path / "a" / "metrics.json").read_text())
    init, models = doc["info"]["imu_init"], doc["models"]
    assert 0 < init["gps_used_s"] <= 5.0 < init["drive_s"]
    assert models["vision"]["init_gps_s"] == 0.0
    assert models["imu"]["init_gps_s"] == models["vision_imu.causal"]["init_gps_s"] \
        == init["gps_used_s"]
    assert models["gps"]["init_gps_s"] == models["vision_imu_gps"]["init_gps_s"] \
        > init["gps_used_s"]
    report = (tmp_path / "a" / "report.md").read_text()
    assert "had the fixes of the whole drive" not in report
    # the causal all-three track's start: 5 s after its first course, past the drive's end
    assert models["vision_imu_gps.causal"]["init_state_gps_s"] >= 0.9 * init["drive_s"]
    assert "vision_imu_gps.causal started from" in report
    run_and_write(compose_plain(shared_cache, ["sensors=vision_imu_gps", "imu.align_window_s=10"]),
                  tmp_path / "b")
    init = json.loads((tmp_path / "b" / "metrics.json").read_text())["info"]["imu_init"]
    assert init["gps_used_s"] == pytest.approx(init["drive_s"], abs=0.2)
    report = (tmp_path / "b" / "report.md").read_text()
    assert "imu, vision_imu, vision_imu.causal had the fixes of the whole drive" in report


def test_the_note_only_where_the_window_covers_the_drive() -> None:
    models = {"imu": {}, "imu_gps": {}, "imu_gps.causal": {}, "gps": {}}
    long = {"gps_used_s": 35.1, "drive_s": 114.5}  # drive 0020: 35.1 s of 114.5 s
    assert init_gps_note(long, models) is None
    short = {"gps_used_s": 5.46, "drive_s": 5.46}
    assert init_gps_note(short, models).startswith(
        "the IMU's initial state used 5.5 s of GPS fixes of this 5.5 s drive: imu had")
    assert init_gps_note(short, {"gps": {}, "imu_gps": {}}) is None  # no model without GPS
    assert init_gps_note(None, models) is None


def test_the_causal_start_note_only_where_its_fixes_cover_the_drive() -> None:
    """The causal track of a model with GPS that started from the fixes of the whole drive
    (``init_state_gps_s``, decision 0033) is named; one that saw a part of them is not."""
    drive = {"gps_used_s": 5.0, "drive_s": 5.4}
    models = {"imu_gps": {"init_gps_s": 5.4}, "imu_gps.causal": {"init_state_gps_s": 5.4},
              "vision_imu_gps.causal": {"init_state_gps_s": 5.0}}
    assert causal_start_note(drive, models) == (
        "imu_gps.causal, vision_imu_gps.causal started from 5.4 s of GPS fixes of this 5.4 s "
        "drive: the fixes of the whole drive (their start takes imu.align_window_s after the "
        "first fix that shows a course)")
    assert causal_start_note({"drive_s": 114.5}, {"imu_gps.causal": {"init_state_gps_s": 6.1}}) \
        is None
    assert causal_start_note(None, models) is None


@pytest.mark.parametrize(("overrides", "leaks"), [
    (["calibration=same_sequence"], True), ([], False), (["sigma=manufacturer"], False)])
def test_a_run_with_leakage_says_so_at_the_top(shared_cache: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str],
                                               overrides: list[str], leaks: bool) -> None:
    """Sigmas from the scored drive's own truth (``calibration=same_sequence``): the report's
    note and the printed summary say so; the synthetic default (the next seed's truth) and
    datasheet sigmas: neither does."""
    from odofuse.pipeline.app import print_summary

    run_and_write(compose_plain(shared_cache, ["sensors=imu_gps", *overrides]), tmp_path)
    line = "sigmas measured against this drive's own ground truth"
    head = (tmp_path / "report.md").read_text().split("| model")[0]
    assert (line in head) == leaks
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["calibration"]["leakage"] == leaks
    print_summary({"models": doc["models"], "calibration": doc["calibration"]}, False)
    assert (line in capsys.readouterr().out) == leaks
