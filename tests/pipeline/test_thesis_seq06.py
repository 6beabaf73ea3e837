"""The thesis's claim on real data: on KITTI 06 frames 0-50, vision + IMU + GPS beats each
sensor alone (method.md section 8, claim 1), with the thesis cascade and odofuse's filter.

The thesis's GPS is RTK-grade (its Table 6 GPS RMS is 0.0703 m), so ``experiment=thesis``
uses ``gps=rtk``. The models are compared over the frames that all of them have a pose for
(GPS alone has none on the twelve OXTS records the logger filled in).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.pipeline.app import execute
from tests.pipeline.conftest import compose_plain

SINGLE = ("vision", "imu", "gps")


@pytest.fixture(scope="module")
def seq06_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("seq06")


@pytest.mark.kitti
@pytest.mark.parametrize("estimator", ["cascade", "joint"])
def test_fused_beats_every_single_sensor_on_seq06(kitti_root: Path, seq06_cache: Path,
                                                  estimator: str) -> None:
    plain = compose_plain(seq06_cache, [
        "experiment=thesis", f"fusion={estimator}", "dataset=kitti_odometry",
        f"dataset.root={kitti_root / 'odometry'}", "dataset.sequence=06",
        f"dataset.raw_root={kitti_root / 'raw'}", "dataset.last=50"])
    arts, _ = execute(plain, ("metrics",))
    models = arts["metrics"]["models"]
    assert models["gps"]["n_common_frames"] == 39  # 51 frames less 12 filled-in records
    fused = models["vision_imu_gps"]["position_rms_common_m"]
    singles = {s: models[s]["position_rms_common_m"] for s in SINGLE}
    assert all(fused < v for v in singles.values()), (fused, singles)
    # the filled-in records gave no fix, and the registration of the two truths left them out
    assert "12 of records the logger filled in" in arts["gps"].detail
    imu = arts["imu"]
    assert imu.filled.sum() == 12 and imu.filled[:12].all()
    assert (imu.samples.gyro_radps[:12] == imu.samples.gyro_radps[12]).all()  # held
    assert models["gps"]["position_rms_m"] < 0.073  # RTK fixes against poses/06: 0.058 m


@pytest.mark.kitti
def test_seq06_scored_against_real_truth_only(kitti_root: Path, seq06_cache: Path) -> None:
    """Records 0-11 of the drive were filled in by the logger, and so is the truth of
    frames 0-11 (poses/06.txt was made from the same OXTS): it is not scored, and the
    relative models are anchored at frame 12. There vision+IMU beats vision."""
    plain = compose_plain(seq06_cache, [
        "experiment=thesis", "fusion=joint", "sensors=vision_imu", "dataset=kitti_odometry",
        f"dataset.root={kitti_root / 'odometry'}", "dataset.sequence=06",
        f"dataset.raw_root={kitti_root / 'raw'}", "dataset.last=50"])
    arts, _ = execute(plain, ("report",))
    metrics = arts["metrics"]
    models = metrics["models"]
    assert metrics["info"]["truth_left_out_frames"] == 12
    assert "anchored at frame 12" in arts["report"]["report.md"].decode()  # said in the report
    assert len(metrics["ground_truth"]) == 39 and metrics["ground_truth"].t_s[0] > 1.0
    assert "anchored at frame 12" in metrics["info"]["evaluation"]
    # the written tracks are the scored ones: a relative one sits on the truth at frame 12
    np.testing.assert_allclose(metrics["trajectories"]["vision"].T_world_body[12],
                               metrics["ground_truth"].T_world_body[0], atol=1e-9)
    vision, fused = (models[m]["position_rms_common_m"] for m in ("vision", "vision_imu"))
    assert fused < vision, (fused, vision)
    # measured: vision 0.198 m, vision+IMU 0.160 m (0.231 / 0.278 scored from
    # frame 0 against the made-up truth)
    assert vision < 0.25 and fused < 0.20
    # the KITTI benchmark's way, every frame scored against poses/06.txt from frame 0
    arts, _ = execute({**plain, "metrics": {**plain["metrics"], "filled_truth": "keep"}},
                      ("metrics",))
    kept = arts["metrics"]
    assert len(kept["ground_truth"]) == 51 and "anchored" not in kept["info"]["evaluation"]
    # measured: vision ATE 0.231 m, vision+IMU 0.278 m
    assert 0.20 < kept["models"]["vision"]["ate_rmse_m"] < 0.29
    assert kept["models"]["vision"]["ate_rmse_m"] != models["vision"]["ate_rmse_m"]
