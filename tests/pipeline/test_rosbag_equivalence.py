"""A bag written from a KITTI raw drive gives the figures ``dataset=kitti_raw`` gives on
that drive (``gps.simulate=true``: the same error model on the same fixes)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from odofuse.io.rosbag_write import write_kitti_raw_bag
from odofuse.pipeline.app import run_and_write
from tests.pipeline.conftest import compose_plain

# OXTS fields a bag does not carry (NavSatFix has no OXTS position accuracy)
OXTS_ONLY = {"truth_pos_accuracy_max_m", "truth_pos_accuracy_median_m", "n_truth_poor_frames",
             "truth_poor_pct"}


def _figures(out: Path, overrides: list[str]) -> dict[str, dict[str, float]]:
    run_and_write(compose_plain(out, ["sensors=imu_gps", *overrides]), out)
    models = json.loads((out / "metrics.json").read_text())["models"]
    return {m: {k: float(v) for k, v in fig.items()
                if isinstance(v, (int, float)) and not isinstance(v, bool)}
            for m, fig in models.items()}


def test_drive_0020_bag_gives_the_kitti_raw_figures(kitti_root: Path, tmp_path: Path) -> None:
    raw = kitti_root / "raw"
    bag = write_kitti_raw_bag(raw, "2011_09_30", "0020", tmp_path / "d0020.bag",
                              images=False)
    ref = _figures(tmp_path / "raw", ["dataset=kitti_raw", f"dataset.root={raw}",
                                      "dataset.date=2011_09_30", "dataset.drive=0020"])
    got = _figures(tmp_path / "bag", ["dataset=rosbag", f"dataset.path={bag}",
                                      "gps.simulate=true"])
    assert set(got) == set(ref) == {"imu", "gps", "imu_gps", "imu_gps.causal"}
    for model, figs in ref.items():
        assert set(got[model]) == set(figs) - OXTS_ONLY, model
        for key, value in got[model].items():
            # measured: every figure equal to 9e-16
            assert math.isclose(value, figs[key], rel_tol=0, abs_tol=1e-6), (model, key)
