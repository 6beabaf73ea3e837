"""The configs of the other drives a run calibrates on (``calibration.sequences``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from odofuse.errors import ConfigError
from odofuse.pipeline.variants import variant_config
from tests.pipeline.conftest import compose_plain


def test_the_synthetic_datasets_calibrate_on_the_next_seed(tmp_path: Path) -> None:
    """``dataset=synthetic*`` chooses ``calibration=other_seed`` ("+1": the seed after the
    scored one); a command-line choice and ``experiment=thesis`` (the evaluated drive, as
    the thesis) win over it; a KITTI dataset keeps the drive itself."""
    for dataset in ("synthetic", "synthetic_long", "synthetic_highway"):
        plain = compose_plain(tmp_path, [f"dataset={dataset}"])
        assert plain["calibration"]["sequences"] == ["+1"], dataset
    assert compose_plain(tmp_path, ["calibration=same_sequence"])["calibration"] == {
        "sequences": []}
    assert compose_plain(tmp_path, ["experiment=thesis"])["calibration"]["sequences"] == []
    kitti = compose_plain(tmp_path, ["dataset=kitti_raw", "dataset.root=r",
                                     "dataset.date=2011_09_26", "dataset.drive=0039"])
    assert kitti["calibration"]["sequences"] == []


def test_plus_n_names_the_seed_n_after_the_scored_one(tmp_path: Path) -> None:
    plain = compose_plain(tmp_path, ["dataset.seed=4", "dataset.first=10"])
    other = variant_config(plain, "+1")
    assert other["dataset"]["seed"] == 5 and other["dataset"]["first"] == 0
    assert other["calibration"] == {"sequences": []}  # no calibration of its own
    assert variant_config(plain, "2")["dataset"]["seed"] == 2
    assert plain["dataset"]["seed"] == 4  # the scored drive's config is not touched
    with pytest.raises(ConfigError, match=r"calibration\.sequences.*'\+N'"):
        variant_config(plain, "next")
