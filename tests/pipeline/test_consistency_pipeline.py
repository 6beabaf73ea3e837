"""Position covariance files and consistency figures of a run: written, scored as written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from odofuse.core.consistency import position_consistency
from odofuse.core.metrics import associate_by_time
from odofuse.io.covariance_files import read_covariance
from odofuse.io.trajectory_files import read_tum
from odofuse.pipeline.app import run_and_write
from tests.pipeline.conftest import compose_plain

FUSED = ("vision_imu", "vision_imu.causal", "vision_imu_gps", "vision_imu_gps.causal")


def test_every_fused_track_has_its_covariance_file_and_figures(shared_cache: Path,
                                                               tmp_path: Path) -> None:
    run_and_write(compose_plain(shared_cache), tmp_path)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    traj = tmp_path / "trajectories"
    gt = read_tum(traj / "ground_truth.tum.txt")
    for model in FUSED:
        cov = read_covariance(traj / f"{model}.cov.txt")
        tum = read_tum(traj / f"{model}.tum.txt")
        np.testing.assert_array_equal(cov.t_s, tum.t_s)
        assert (cov.world, cov.body) == ("cam0_first", "cam0")
        # a relative track's covariance is of its position relative to its first pose
        relative = "gps" not in model
        assert (cov.anchor_t_s == tum.t_s[0]) if relative else cov.anchor_t_s is None
        if relative:
            np.testing.assert_allclose(cov.cov_m2[0], 0.0, atol=1e-12)
        # the figures are those of the written files (the anchor, whose error is zero by
        # construction, left out)
        est, ref = associate_by_time(tum, gt, max_diff_s=0.02)
        keep = est.t_s != cov.anchor_t_s
        pc = position_consistency((est.p_world_m - ref.p_world_m)[keep],
                                  cov.cov_m2[np.searchsorted(tum.t_s, est.t_s[keep])])
        assert pc.n_frames == len(est) - int(relative)
        figures = doc["models"][model]
        assert figures["nees_pos_mean"] == pytest.approx(pc.nees_mean, rel=1e-6)
        assert figures["pos_3sigma_coverage"] == pytest.approx(pc.coverage_3sigma)
    for model in ("vision", "imu", "gps"):  # single sensors state no covariance
        assert "nees_pos_mean" not in doc["models"][model]
        assert not (traj / f"{model}.cov.txt").exists()


def test_synthetic_drive_imu_gps_consistency(tmp_path: Path) -> None:
    """The default synthetic drive's IMU (a consumer MEMS: biases 0.05 m/s^2, 5e-4 rad/s)
    under the IMU+GPS filter, which starts from the biases the 3 s of rest measure (beyond
    their noise here) and their measured stds. The GPS innovations then choose the smallest
    position random walk of the search (0.003 m/sqrt(s)); measured NEES 1.59 causal, 2.40
    smoothed (3 is consistent), 3-sigma coverage 1.000 for both. Bounds near those."""
    plain = compose_plain(tmp_path, ["dataset.synthetic.route.n_frames=300",
                                     "dataset.synthetic.route.rest_start_s=3.0",
                                     "dataset.synthetic.camera.render_images=false",
                                     "sensors=imu_gps"])
    run_and_write(plain, tmp_path / "run")
    doc = json.loads((tmp_path / "run" / "metrics.json").read_text())
    models = doc["models"]
    bias = doc["info"]["imu_bias"]  # both rest biases beyond their noise: kept, with stds
    assert "accel bias kept" in bias["detail"] and "gyro bias kept" in bias["detail"]
    assert bias["sigma_gyro_radps"] > 0 and 2.5 < bias["rest_s"] < 3.0
    assert abs(bias["gyro_radps"][2]) > 3 * bias["sigma_gyro_radps"]
    causal, smoothed = models["imu_gps.causal"], models["imu_gps"]
    assert causal["pos_3sigma_coverage"] >= 0.99
    assert 1.27 <= causal["nees_pos_mean"] <= 1.99
    assert smoothed["pos_3sigma_coverage"] >= 0.99
    assert 1.92 <= smoothed["nees_pos_mean"] <= 2.99
    assert smoothed["pos_rw_m_per_sqrt_s"] <= 0.01
