"""Visual odometry: PnP stage on synthetic geometry, failure handling, real KITTI 06."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geometry import inv_T, make_T, so3_exp, so3_log, transform_points
from odofuse.core.types import StereoCalib
from odofuse.data.sequence import StereoFrames
from odofuse.errors import ConfigError
from odofuse.vision._features import Features
from odofuse.vision._stereo_ba import StereoObs, refine_stereo_ba
from odofuse.vision.depth import SgbmParams
from odofuse.vision.vo import (
    REFINEMENTS,
    FrameFeatures,
    KltFeatures,
    LmRefine,
    OrbFeatures,
    PnpParams,
    PointParams,
    SiftFeatures,
    VoParams,
    VoResult,
    estimate_pair,
    estimate_pose_pnp,
    run_vo,
)

K = np.array([[707.0, 0.0, 601.0], [0.0, 707.0, 183.0], [0.0, 0.0, 1.0]])
BASELINE_M = 0.537


def _scene(rng: np.random.Generator, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """Points in front of cam0 at t and a car-like motion T_prev_curr."""
    p = np.column_stack([rng.uniform(-10, 10, n), rng.uniform(-2, 2, n), rng.uniform(4, 20, n)])
    T_prev_curr = make_T(so3_exp(rng.normal(0, 0.02, 3)), [0.05, -0.02, 1.2])
    return p, T_prev_curr


def _preset(vo: str, depth: str | None = None, overrides: tuple[str, ...] = ()) -> tuple:
    """The VO and stereo settings of ``vo=<vo>`` (``depth=<depth>``) as the config
    composes them."""
    from odofuse.pipeline.presets import vision_preset

    return vision_preset(vo, depth, overrides)


def _project(p_cam: np.ndarray) -> np.ndarray:
    uv = p_cam @ K.T
    return uv[:, :2] / uv[:, 2:3]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("refine", ["none", "lm"])
def test_pnp_recovers_known_motion_with_outliers(seed: int, refine: str) -> None:
    rng = np.random.default_rng(seed)
    p_prev, T_prev_curr = _scene(rng)
    uv = _project(transform_points(inv_T(T_prev_curr), p_prev)) + rng.normal(0, 0.3, (300, 2))
    bad = rng.choice(300, 60, replace=False)
    uv[bad] += rng.uniform(-80, 80, (60, 2))
    vo = VoParams(refine=REFINEMENTS[refine](), pnp=PnpParams(seed=seed))
    T_curr_prev, inliers = estimate_pose_pnp(p_prev, uv, K, vo)
    assert T_curr_prev is not None
    T_est = inv_T(T_curr_prev)
    # worst of the six cases: 2.7e-3 m, 1.4e-4 rad
    assert np.linalg.norm(T_est[:3, 3] - T_prev_curr[:3, 3]) < 3.4e-3
    assert np.linalg.norm(so3_log(T_est[:3, :3].T @ T_prev_curr[:3, :3])) < 1.8e-4
    assert len(np.intersect1d(inliers, bad)) <= 2
    assert len(inliers) > 180  # of 240 true inliers; RANSAC keeps the best hypothesis


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lm_inlier_ratio_drops_biased_inliers(seed: int) -> None:
    # the 60 farthest points on the right err by 0.7-0.9 px in u (windows on an occlusion
    # edge): inside RANSAC's 1 px, they bias the LM pose; the second pass drops them
    rng = np.random.default_rng(seed)
    p_prev, T_prev_curr = _scene(rng)
    uv = _project(transform_points(inv_T(T_prev_curr), p_prev)) + rng.normal(0, 0.1, (300, 2))
    right = np.flatnonzero(uv[:, 0] > K[0, 2])
    biased = right[np.argsort(-p_prev[right, 2])[:60]]
    uv[biased, 0] += rng.uniform(0.7, 0.9, 60)
    errs, inl = {}, {}
    for ratio in (0.0, 2.0):
        vo = VoParams(refine=LmRefine(inlier_ratio=ratio), pnp=PnpParams(seed=seed))
        T_cp, inl[ratio] = estimate_pose_pnp(p_prev, uv, K, vo)
        assert T_cp is not None
        errs[ratio] = np.linalg.norm(so3_log(inv_T(T_cp)[:3, :3].T @ T_prev_curr[:3, :3]))
    assert len(np.intersect1d(inl[0.0], biased)) > 40  # one pass keeps most of them
    assert len(np.intersect1d(inl[2.0], biased)) < 10
    assert len(inl[2.0]) > 200
    assert errs[2.0] < 0.5 * errs[0.0], errs
    with pytest.raises(ConfigError, match="vo.refine.inlier_ratio"):
        LmRefine(inlier_ratio=0.5)


def test_stereo_ba_refines_towards_truth() -> None:
    rng = np.random.default_rng(5)
    p_prev, T_prev_curr = _scene(rng, 200)
    T_cp = inv_T(T_prev_curr)
    p_curr = transform_points(T_cp, p_prev)
    fb = K[0, 0] * BASELINE_M
    obs_prev = StereoObs(_project(p_prev) + rng.normal(0, 0.2, (200, 2)),
                         fb / p_prev[:, 2] + rng.normal(0, 0.2, 200))
    obs_curr = StereoObs(_project(p_curr) + rng.normal(0, 0.2, (200, 2)),
                         fb / p_curr[:, 2] + rng.normal(0, 0.2, 200))
    T0 = T_cp @ make_T(so3_exp([0.003, -0.004, 0.002]), [0.05, 0.03, -0.08])
    p0 = p_prev * (1 + rng.normal(0, 0.02, (200, 1)))
    T_ref, res = refine_stereo_ba(T0, p0, obs_prev, obs_curr, K, BASELINE_M, max_nfev=50)
    err0 = np.linalg.norm((inv_T(T0) - T_prev_curr)[:3, 3])
    err1 = np.linalg.norm((inv_T(T_ref) - T_prev_curr)[:3, 3])
    assert err0 > 0.08 and err1 < 0.04 and err1 < 0.4 * err0
    assert np.median(res) < 0.4


def test_vo_params_validation_and_presets() -> None:
    with pytest.raises(ConfigError, match="vo.pnp.solver"):
        PnpParams(solver="P4P")
    with pytest.raises(ConfigError, match="vo.features"):
        VoParams(features="surf")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="vo.pnp.min_inliers"):
        PnpParams(min_inliers=3)
    with pytest.raises(ConfigError, match="vo.points.max_depth_m"):
        PointParams(min_depth_m=5.0, max_depth_m=5.0)
    assert _preset("orb")[0].detector == "orb" and VoParams().detector == "sift"
    assert VoParams().depth_limit_m(0.5) == pytest.approx(20.0)
    assert VoParams(points=PointParams(max_depth_m=30.0)).depth_limit_m(0.5) == 30.0
    assert _preset("sift") == (VoParams(), SgbmParams())  # the classes' defaults: vo=sift


def _kitti_frames(kitti_root: Path, last: int) -> tuple[StereoFrames, StereoCalib, np.ndarray]:
    from odofuse.data.loaders import load_kitti_odometry

    seq = load_kitti_odometry(kitti_root / "odometry", "06", 0, last)
    return seq.require_frames(), seq.require_calib(), seq.require_ground_truth().T_world_body


def _black_then(frames: StereoFrames, black: set[int]) -> StereoFrames:
    def reader(path: Path) -> np.ndarray:
        img = frames.reader(path)
        return np.zeros_like(img) if int(path.stem) in black else img

    return StereoFrames(frames.left_paths, frames.right_paths, reader)


@pytest.mark.kitti
def test_black_frame_pair_is_marked_failed_not_a_crash(kitti_root: Path) -> None:
    frames, calib, _ = _kitti_frames(kitti_root, 4)
    calls: list[int] = []
    res = run_vo(_black_then(frames, {2}), calib, *_preset("orb"), progress=calls.append)
    assert isinstance(res, VoResult)
    assert sum(calls) == len(frames) == 5
    np.testing.assert_array_equal(res.failed, [False, True, True, False])
    assert res.n_failed == 2
    # constant velocity: failed pairs carry the previous relative motion
    np.testing.assert_allclose(res.T_prev_curr[1], res.T_prev_curr[0])
    np.testing.assert_allclose(res.T_prev_curr[2], res.T_prev_curr[0])
    assert res.T_first_cam0().shape == (5, 4, 4)
    assert res.n_inliers[1] == 0 and np.isnan(res.reproj_rms_px[1])


def _rmse_drift(T_est: np.ndarray, T_gt: np.ndarray) -> tuple[float, float]:
    e = np.linalg.norm(T_est[:, :3, 3] - T_gt[:, :3, 3], axis=1)
    path_m = np.linalg.norm(np.diff(T_gt[:, :3, 3], axis=0), axis=1).sum()
    return float(np.sqrt(np.mean(e**2))), float(e[-1] / path_m)


@pytest.mark.kitti
def test_sift_vo_on_kitti06_meets_targets(kitti_root: Path) -> None:
    """``vo=sift`` (SIFT+SGBM, the thesis recipe) meets its bounds on KITTI 06."""
    import cv2

    cv2.setNumThreads(2)
    frames, calib, T_gt = _kitti_frames(kitti_root, 50)
    res = run_vo(frames, calib, *_preset("sift"))
    rmse_m, drift = _rmse_drift(res.T_first_cam0(), T_gt)
    assert res.n_failed == 0
    assert rmse_m <= 0.25, rmse_m
    assert drift <= 0.006, drift


def _frame(p_cam0_m: np.ndarray, desc: np.ndarray) -> FrameFeatures:
    fb = K[0, 0] * BASELINE_M
    return FrameFeatures(Features(_project(p_cam0_m), desc), fb / p_cam0_m[:, 2], p_cam0_m)


@pytest.mark.parametrize("guess", ["true", "off", "none"])
def test_guided_pair_recovers_motion_and_falls_back(guess: str) -> None:
    """Guided by the true motion, or by a guess 3 m off (its window misses, the pair falls
    back to matching all keypoints), or with no guess: the same motion comes out."""
    rng = np.random.default_rng(11)
    p_prev, T_prev_curr = _scene(rng, 400)
    p_curr = transform_points(inv_T(T_prev_curr), p_prev)
    desc = rng.integers(0, 256, (400, 32), dtype=np.uint8)
    perm = rng.permutation(400)
    prev = _frame(p_prev, desc)
    curr = _frame(p_curr[perm], desc[perm])
    calib_like = type("C", (), {"K": K, "baseline_m": BASELINE_M})()
    vo = _preset("orb")[0]
    T_guess = {"true": T_prev_curr, "off": make_T(np.eye(3), [3.0, 0.0, 0.0]), "none": None}
    est = estimate_pair(prev, curr, calib_like, vo, T_guess[guess])  # type: ignore[arg-type]
    assert est.T_prev_curr is not None
    np.testing.assert_allclose(est.T_prev_curr, T_prev_curr, atol=1e-6)
    assert est.n_inliers >= 300
    if guess == "off":  # the guided attempt alone fails: the result came from the fallback
        from odofuse.vision.vo.pose import _estimate_pair

        alone = _estimate_pair(prev, curr, calib_like, vo, T_guess[guess])  # type: ignore[arg-type]
        assert alone.T_prev_curr is None or alone.n_inliers < vo.features.guided_min_inliers


def test_new_vo_params_validation() -> None:
    with pytest.raises(ConfigError, match="vo.features.guided_radius_px"):
        OrbFeatures(guided_radius_px=-1.0)
    with pytest.raises(ConfigError, match="vo.features.max_descriptor_distance"):
        SiftFeatures(max_descriptor_distance=0.0)
    with pytest.raises(ConfigError, match="vo.features.n_features"):
        OrbFeatures(n_features=0)
    assert SiftFeatures(n_features=0).n_features == 0  # SIFT: keep all
    assert VoParams().features.guided_radius_px == 0.0
    assert _preset("orb")[0].features.guided_radius_px > 0


@pytest.mark.kitti
def test_fast_vo_on_kitti06_meets_targets(kitti_root: Path) -> None:
    import cv2

    cv2.setNumThreads(2)
    frames, calib, T_gt = _kitti_frames(kitti_root, 50)
    res = run_vo(frames, calib, *_preset("orb"))
    rmse_m, drift = _rmse_drift(res.T_first_cam0(), T_gt)
    assert res.n_failed == 0
    assert rmse_m <= 0.27, rmse_m  # 0.211 m
    assert drift <= 0.0073, drift  # 0.58 %


def test_klt_params_validation() -> None:
    with pytest.raises(ConfigError, match="vo.features.fb_max_px"):
        KltFeatures(fb_max_px=0.0)
    with pytest.raises(ConfigError, match="vo.features.n_features"):
        KltFeatures(n_features=0)
    with pytest.raises(ConfigError, match="vo.features.max_age"):
        KltFeatures(max_age=-1)
    with pytest.raises(ConfigError, match="vo.features.err_ratio"):
        KltFeatures(err_ratio=float("nan"))
    vo, ncc = _preset("klt")
    assert vo.detector == "klt" and _preset("klt", "lk")[1].method == "lk"
    assert ncc.method == "ncc" and ncc.patch_radius_px == 3


@pytest.mark.kitti
@pytest.mark.parametrize(("depth", "max_rmse_m", "max_drift"), [
    # KLT tracking with LK stereo: measured RMSE 0.259 m, end drift 0.59 %
    ("lk", 0.33, 0.0074),
    # the KLT preset (KLT tracking, NCC row stereo): measured 0.223 m, 0.42 %
    ("ncc", 0.28, 0.0053),
])
def test_klt_vo_on_kitti06(kitti_root: Path, depth: str, max_rmse_m: float,
                           max_drift: float) -> None:
    """KLT VO on KITTI 06 frames 0-50; bounds about 1.25x what each measured."""
    import cv2

    cv2.setNumThreads(2)
    frames, calib, T_gt = _kitti_frames(kitti_root, 50)
    res = run_vo(frames, calib, *_preset("klt", depth))
    rmse_m, drift = _rmse_drift(res.T_first_cam0(), T_gt)
    assert res.n_failed == 0
    assert rmse_m <= max_rmse_m, rmse_m
    assert drift <= max_drift, drift


@pytest.mark.kitti
def test_klt_preset_vo_on_drive_0039(kitti_root: Path) -> None:
    """The KLT preset on raw drive 0039 (160 frames, 137 m); bounds about 1.25x what it
    measured (KITTI t_err 0.44 %, ATE after SE(3) alignment 0.205 m)."""
    import cv2

    from odofuse.core.kitti_devkit import kitti_segment_errors
    from odofuse.core.metrics import ate
    from odofuse.data.loaders import load_kitti_raw

    cv2.setNumThreads(2)
    seq = load_kitti_raw(kitti_root / "raw", "2011_09_26", "0039")
    res = run_vo(seq.require_frames(), seq.require_calib(), *_preset("klt"))
    gt = seq.require_ground_truth()
    est = type(gt)(gt.t_s, res.T_first_cam0(), gt.world, gt.body)
    t_err = float(np.mean(kitti_segment_errors(est, gt).t_err_per_m))
    assert res.n_failed == 0
    assert t_err <= 0.0055, t_err
    assert ate(est, gt, "se3")["ate_se3_rmse_m"] <= 0.26


@pytest.mark.parametrize("preset", ["sift", "orb", "klt", "klt_f2f"])
def test_feature_threads_change_no_result(tmp_path: Path, preset: str) -> None:
    """Per-frame features computed ahead by 2 threads give the 1-thread result exactly
    (KLT tracks from the previous frame and stays in order)."""
    from odofuse.data.loaders import load_synthetic
    from tests.data.conftest import TINY, TINY_SEED

    seq = load_synthetic(tmp_path, TINY, TINY_SEED)
    vo, depth = _preset(preset, overrides=("depth.num_disparities=32",) * (preset == "sift"))
    one, two = (run_vo(seq.require_frames(), seq.require_calib(), vo, depth, n_threads=n)
                for n in (1, 2))
    assert one.n_failed < len(one)
    np.testing.assert_array_equal(one.T_prev_curr, two.T_prev_curr)
    np.testing.assert_array_equal(one.n_inliers, two.n_inliers)


@pytest.mark.parametrize("preset", ["sift", "klt_f2f"])
def test_feature_thread_errors_reach_the_caller(preset: str) -> None:
    """A frame that cannot be read, or whose stereo fails (KLT: in the second thread), fails
    the run with its own error, whatever the threads."""
    from odofuse.errors import DataFormatError
    from odofuse.vision.vo import frame_features_deferred, run_vo_on_features

    img = np.zeros((96, 256), np.uint8)
    calib = StereoCalib(K=K, baseline_m=BASELINE_M, image_size_px=(256, 96))
    vo = _preset(preset)[0]

    def features(i: int, detector: object = None, deferred: bool = False) -> object:
        if i == 3:
            raise DataFormatError(f"frame {i}: unreadable")
        rest = frame_features_deferred(img, img, calib, vo, SgbmParams(num_disparities=16),
                                       detector)
        if i == 5:
            def fail() -> FrameFeatures:
                raise DataFormatError(f"frame {i}: stereo failed")
            rest = fail
        return rest if deferred else rest()

    for n in (1, 2):
        with pytest.raises(DataFormatError, match="frame 3"):
            run_vo_on_features(8, features, calib, vo, n_threads=n)
        with pytest.raises(DataFormatError, match="frame 5"):
            run_vo_on_features(8, lambda i, d=None, deferred=False: features(
                i + 2 * (i >= 3), d, deferred), calib, vo, n_threads=n)


# bounds about 1.25x what each measured: 06 RMSE, end drift; 0039 KITTI t_err, ATE after an
# SE(3) alignment (truth at the images' times). klt_f2f (the default, far points as
# bearings): 0.290 m, 0.747 %; 0.558 %, 0.199 m (decision 0024: with them dropped 0.229 m,
# 0.434 %; 0.494 %, 0.237 m). klt_dense: 0.229 m, 0.435 %; 0.474 %, 0.231 m. SIFT+SGBM's
# figures (docs/decisions/0001-default-vo-klt-f2f.md): 0.231 m, 0.444 %; 0.741 %, 0.313 m.
@pytest.mark.kitti
@pytest.mark.parametrize(("preset", "bounds"), [
    ("klt_f2f", (0.36, 0.0093, 0.0070, 0.25)),
    ("klt_dense", (0.287, 0.0054, 0.0059, 0.29)),
])
def test_klt_presets_on_kitti06_and_drive_0039(kitti_root: Path, preset: str,
                                               bounds: tuple[float, ...]) -> None:
    """``vo=klt_f2f`` (the default: frame-to-frame KLT with sub-pixel NCC stereo) and
    ``vo=klt_dense`` (KLT tracks kept, 9 px window) on both KITTI drives."""
    import cv2

    from odofuse.core.kitti_devkit import kitti_segment_errors
    from odofuse.core.metrics import ate
    from odofuse.data.loaders import load_kitti_raw

    cv2.setNumThreads(2)
    vo, depth = _preset(preset)  # both bring depth=ncc_sub
    frames, calib, T_gt = _kitti_frames(kitti_root, 50)
    res = run_vo(frames, calib, vo, depth)
    rmse_m, drift = _rmse_drift(res.T_first_cam0(), T_gt)
    assert res.n_failed == 0
    assert rmse_m <= bounds[0], rmse_m
    assert drift <= bounds[1], drift
    seq = load_kitti_raw(kitti_root / "raw", "2011_09_26", "0039")
    res = run_vo(seq.require_frames(), seq.require_calib(), vo, depth)
    gt = seq.require_ground_truth()
    est = type(gt)(gt.t_s, res.T_first_cam0(), gt.world, gt.body)
    assert res.n_failed == 0
    t_err = float(np.mean(kitti_segment_errors(est, gt).t_err_per_m))
    assert t_err <= bounds[2], t_err
    ate_m = ate(est, gt, "se3")["ate_se3_rmse_m"]
    assert ate_m <= bounds[3], ate_m


def test_stereo_of_tracks_in_their_last_frame_is_skipped_without_changing_a_pose(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With ``vo.features.max_age=1`` (the default ``klt_f2f``) every frame's tracked corners end
    there: their depth is NaN, the new corners' is the row search's, and the poses are those
    of a run that computes the depth of all of them."""
    import odofuse.vision.vo.frame as vo_mod
    from odofuse.data.loaders import load_synthetic
    from odofuse.vision.depth import keypoint_disparity_px
    from tests.data.conftest import TINY, TINY_SEED

    seq = load_synthetic(tmp_path, TINY, TINY_SEED)
    frames, calib = seq.require_frames(), seq.require_calib()
    vo, depth = _preset("klt_f2f")
    det = vo.make_detector()
    n_skipped = 0
    for i in range(4):
        left, right = frames.pair(i)
        ff = vo_mod.frame_features(left, right, calib, vo, depth, det)
        n_end = det.n_ended
        assert (n_end > 0) == (i > 0)
        assert np.all(np.isnan(ff.disp_px[:n_end]))
        np.testing.assert_array_equal(
            ff.disp_px[n_end:], keypoint_disparity_px(left, right, ff.feats.uv_px[n_end:], depth))
        n_skipped += n_end
    assert n_skipped > 100
    n_searched: list[int] = []

    def counted(left: np.ndarray, right: np.ndarray, uv: np.ndarray, *args: object,
                **kwargs: object) -> np.ndarray:
        n_searched.append(len(uv))
        return keypoint_disparity_px(left, right, uv, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(vo_mod, "keypoint_disparity_px", counted)
    skipped = run_vo(frames, calib, vo, depth)
    n_part = sum(n_searched)
    monkeypatch.setattr(vo_mod, "KltTracker", type("NotATracker", (), {}))  # depth of all
    full = run_vo(frames, calib, vo, depth)
    assert sum(n_searched) - n_part > 1.3 * n_part
    assert skipped.n_failed < len(skipped)
    np.testing.assert_array_equal(skipped.T_prev_curr, full.T_prev_curr)
    np.testing.assert_array_equal(skipped.n_inliers, full.n_inliers)
