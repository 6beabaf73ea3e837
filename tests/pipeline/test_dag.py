"""The declared DAG: order, pruning by sensor set, malformed declarations."""

from __future__ import annotations

from pathlib import Path

import pytest

from odofuse.errors import ConfigError
from odofuse.pipeline.dag import load_dag


def test_declared_pipeline_order() -> None:
    dag = load_dag()
    order = dag.order()
    for a, b in [("dataset", "depth"), ("depth", "vo"), ("gps", "imu"), ("vo", "calibration"),
                 ("calibration", "fusion"), ("fusion", "metrics"), ("metrics", "report")]:
        assert order.index(a) < order.index(b)


@pytest.mark.parametrize(
    ("sensors", "absent"),
    [(["imu", "gps"], {"depth", "vo"}), (["vision"], {"imu", "gps"}),
     (["gps"], {"depth", "vo", "imu"}), (["imu"], {"depth", "vo"}),
     (["vision", "imu", "gps"], set())],
)
def test_sensor_set_prunes(sensors: list[str], absent: set[str]) -> None:
    active = set(load_dag().active(sensors, ["report"]))
    assert not (active & absent)
    assert {"dataset", "calibration", "fusion", "metrics", "report"} <= active
    # the gps step runs for GPS, and for the IMU's initial position and heading
    assert ("gps" in active) == bool({"gps", "imu"} & set(sensors))


def test_malformed_declaration(tmp_path: Path) -> None:
    bad = tmp_path / "p.yaml"
    bad.write_text("steps:\n  a: {fn: x:y, version: 1, inputs: [b]}\n")
    with pytest.raises(ConfigError, match="unknown input 'b'"):
        load_dag(bad)
    bad.write_text("steps:\n  a: {fn: x:y, version: 1, colour: red}\n")
    with pytest.raises(ConfigError, match="colour"):
        load_dag(bad)


def test_version_is_an_optional_manual_override(tmp_path: Path) -> None:
    """The code fingerprints invalidate; no declared step carries a hand-bumped version."""
    p = tmp_path / "p.yaml"
    p.write_text("steps:\n  a: {fn: x:y}\n  b: {fn: x:z, version: 3, inputs: [a]}\n")
    dag = load_dag(p)
    assert dag.steps["a"].version == 0 and dag.steps["b"].version == 3
    assert all(spec.version == 0 for spec in load_dag().steps.values())
    p.write_text("steps:\n  a: {version: 1}\n")
    with pytest.raises(ConfigError, match="needs fn"):
        load_dag(p)
