"""A failed job's traces: one-line reasons, the ``failed.json`` marker, no leftover folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from odofuse.__main__ import CONF_DIR
from odofuse.pipeline.config import register_configs
from odofuse.pipeline.job_status import (
    FAILED_FILE,
    clear_failure,
    hydra_error_line,
    mark_failed,
    one_line,
    read_failure,
    remove_leftovers,
)


def _hydra_fails(*overrides: str) -> BaseException:
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        with pytest.raises((HydraException, OmegaConfBaseException)) as info:
            compose("config", overrides=list(overrides))
    return info.value


def test_one_line_joins_lines() -> None:
    assert one_line(ValueError("a\n\n  b  \nc")) == "a; b; c"
    assert one_line(ValueError("")) == "ValueError"


@pytest.mark.parametrize(("override", "expected"), [
    ("vo.detectr=orb", "Could not override 'vo.detectr'; To append to your config use "
                       "+vo.detectr=orb; Key 'detectr' not in 'VoParamsConf'"),
    ("sensors=lidar", "In 'config': Could not find 'sensors/lidar'; Available options in "
                      "'sensors': gps, imu, imu_gps, imu_gps_speed, vision, vision_gps, "
                      "vision_imu, vision_imu_gps, vision_imu_gps_speed"),
    ("fusion.particles=abc", "Error merging override fusion.particles=abc; Value 'abc' of type "
                             "'str' could not be converted to Integer"),
])
def test_hydra_errors_become_one_line(override: str, expected: str) -> None:
    assert hydra_error_line(_hydra_fails(override)) == expected


def test_mark_read_and_clear_a_failure(tmp_path: Path) -> None:
    assert read_failure(tmp_path) is None
    mark_failed(tmp_path / "job", "bad\nthing", "input", 2)
    doc = json.loads((tmp_path / "job" / FAILED_FILE).read_text())
    assert doc == {"status": "failed", "kind": "input", "exit_code": 2, "error": "bad; thing"}
    assert read_failure(tmp_path / "job")["error"] == "bad; thing"
    assert not list((tmp_path / "job").glob(".failed*"))  # no temporary file left
    (tmp_path / "job" / FAILED_FILE).write_text("{ not json")
    assert read_failure(tmp_path / "job")["error"].startswith("unreadable")
    clear_failure(tmp_path / "job")
    assert read_failure(tmp_path / "job") is None


def _hydra_job(folder: Path) -> Path:
    (folder / ".hydra").mkdir(parents=True)
    for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        (folder / ".hydra" / name).write_text("")
    (folder / "odofuse.log").write_text("odofuse: ERROR: bad\n")
    return folder


def test_remove_leftovers_takes_only_what_hydra_made(tmp_path: Path) -> None:
    run = _hydra_job(tmp_path / "runs" / "2030-01-01" / "12-00-00")
    assert remove_leftovers(run)
    assert not run.exists() and not run.parent.exists()  # the empty date folder goes too
    assert (tmp_path / "runs").is_dir()
    kept = _hydra_job(tmp_path / "runs" / "2030-01-01" / "12-00-01")
    (kept / "metrics.json").write_text("{}")  # an earlier run's result: left alone
    assert not remove_leftovers(kept) and (kept / "odofuse.log").is_file()
    other = _hydra_job(tmp_path / "x")
    (other / ".hydra" / "mine.txt").write_text("")
    assert not remove_leftovers(other) and other.is_dir()
    assert not remove_leftovers(tmp_path / "nope")
