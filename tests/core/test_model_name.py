"""Model names: text round trip, sensor order, what a name says, bad names."""

from __future__ import annotations

import pytest

from odofuse.core.model_name import CAUSAL, SENSORS, ModelName
from odofuse.errors import ConfigError


@pytest.mark.parametrize("text", ["vision", "imu", "gps", "vision_imu", "imu_gps",
                                  "vision_imu_gps", "imu_gps_speed", "vision_imu_gps_speed",
                                  "imu_gps.causal", "vision_imu.causal"])
def test_text_round_trip(text: str) -> None:
    assert str(ModelName.parse(text)) == text


def test_sensors_are_kept_in_the_canonical_order() -> None:
    name = ModelName.of(["gps", "vision", "imu"])
    assert name.sensors == ("vision", "imu", "gps")
    assert str(name) == "vision_imu_gps"
    assert name == ModelName.parse("vision_imu_gps")
    assert SENSORS[0] == "vision" and CAUSAL == ".causal"


def test_what_a_name_says() -> None:
    vig = ModelName.parse("vision_imu_gps.causal")
    assert vig.causal and vig.absolute and vig.fused and vig.uses("imu")
    assert not vig.uses("speed")
    assert vig.estimator_output() == ModelName.parse("vision_imu_gps")
    assert ModelName.parse("vision_imu").causal_track() == ModelName.parse("vision_imu.causal")
    vi = ModelName.parse("vision_imu")
    assert not vi.absolute and vi.fused and not vi.causal
    assert not ModelName.parse("imu").fused
    assert len({ModelName.parse("imu_gps"), ModelName.of(("gps", "imu"))}) == 1


@pytest.mark.parametrize("text", ["", "lidar", "imu_imu", "imu_gps.smoothed", "imu__gps"])
def test_bad_names_are_refused_with_the_text(text: str) -> None:
    with pytest.raises(ConfigError, match="model name"):
        ModelName.parse(text)
