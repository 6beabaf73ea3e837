"""Far points in the VO (``vo.points.far``): as bearings they keep fast motion tracked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.errors import ConfigError
from odofuse.vision.vo import LmRefine, NoRefine, PointParams, VoParams, run_vo


def _preset(vo: str, overrides: tuple[str, ...] = ()) -> tuple:
    from odofuse.pipeline.presets import vision_preset

    return vision_preset(vo, None, overrides)


def test_far_points_setting_is_checked() -> None:
    with pytest.raises(ConfigError, match=r"vo\.points\.far: must be one of"):
        PointParams(far="keep")
    with pytest.raises(ConfigError, match=r"vo\.points\.far=bearing: needs vo/refine=lm"):
        VoParams(refine=NoRefine(), points=PointParams(far="bearing"))
    assert VoParams(refine=LmRefine(), points=PointParams(far="bearing")).points.far == "bearing"


# Drive 0001 at every second frame (2.4 m between frames at most): with the far points
# dropped, 21 inliers a pair are left and the track is 11.5 m off (RMSE); with them as
# bearings, 363 inliers, RMSE 0.119 m, end drift 0.364 % (benchmarks/bench_vo.py
# --drives 0001@2). Bounds about 1.25x.
@pytest.mark.kitti
def test_far_bearings_keep_a_fast_drive_on_track(kitti_root: Path) -> None:
    import cv2

    from odofuse.core.metrics import drift_pct
    from odofuse.data.loaders import load_kitti_raw

    cv2.setNumThreads(2)
    seq = load_kitti_raw(kitti_root / "raw", "2011_09_26", "0001", step=2)
    gt = seq.require_ground_truth()
    runs = {}
    for far in ("drop", "bearing"):
        vo, depth = _preset("klt_f2f", (f"vo.points.far={far}",))
        res = run_vo(seq.require_frames(), seq.require_calib(), vo, depth)
        est = type(gt)(gt.t_s, res.T_first_cam0(), gt.world, gt.body)
        err = np.linalg.norm(est.p_world_m - gt.p_world_m, axis=1)
        runs[far] = (float(np.sqrt(np.mean(err**2))), drift_pct(est, gt), res)
    rmse_m, drift, res = runs["bearing"]
    assert res.n_failed == 0 and res.n_inliers.mean() > 250
    assert rmse_m <= 0.15, rmse_m
    assert drift <= 0.46, drift
    assert runs["drop"][0] > 10 * rmse_m  # the failure this setting is for
