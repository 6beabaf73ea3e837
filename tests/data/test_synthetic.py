"""The synthetic drive: determinism, motion/IMU consistency, exact image geometry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from odofuse.core.geometry import inv_T, so3_log
from odofuse.core.noise import IMU_GRADES, density_to_sample_std
from odofuse.data.loaders import load_kitti_raw, load_synthetic
from odofuse.data.sequence import Sequence
from odofuse.errors import ConfigError
from odofuse.io import kitti
from odofuse.sim.drive import CAMERA_POSES_FILE, generate_drive, render_stereo, synthetic_scene
from odofuse.sim.params import CameraRig, SyntheticParams
from odofuse.sim.route import GRAVITY_MPS2, simulate_motion
from odofuse.sim.sensors import synthetic_T_cam0_imu
from tests.data.conftest import TINY, TINY_SEED

NO_IMAGES = SyntheticParams(camera=CameraRig(render_images=False))
NOISE_FREE = NO_IMAGES.with_parts(imu={"accel_noise_std_mps2": 0.0, "accel_bias_mps2": 0.0,
                                       "gyro_noise_std_radps": 0.0, "gyro_bias_radps": 0.0})


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_same_seed_gives_identical_bytes(tmp_path: Path) -> None:
    small = TINY.with_parts(route={"n_frames": 4})
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        generate_drive(tmp_path / name, small, np.random.default_rng(seed))
    a, b, c = (_files(tmp_path / n) for n in "abc")
    assert a == b
    # pngs, oxts data, timestamps x3, 2 oxts extras, calib, wheel speed
    assert len(a) == 2 * 4 + 4 + 2 + 2 + 3 + 1
    png = next(k for k in a if k.endswith("0000000002.png"))
    assert a[png] != c[png]


def test_parallel_rendering_gives_identical_bytes(tmp_path: Path) -> None:
    small = TINY.with_parts(route={"n_frames": 23})
    told: dict[str, list[int]] = {"one": [], "two": []}
    generate_drive(tmp_path / "one", small, np.random.default_rng(5),
                   progress=told["one"].append)
    generate_drive(tmp_path / "two", small, np.random.default_rng(5), n_jobs=2,
                   progress=told["two"].append)
    assert _files(tmp_path / "one") == _files(tmp_path / "two")
    # the progress callback hears of every frame, a render task (<= 10 frames) at a time
    for counts in told.values():
        assert sum(counts) == 23 and len(counts) == 3 and max(counts) <= 10


def test_reader_ground_truth_is_generator_trajectory(tiny_seq: Sequence) -> None:
    scene = synthetic_scene(TINY, np.random.default_rng(TINY_SEED))
    T = scene.T_level_cam0
    np.testing.assert_allclose(tiny_seq.ground_truth.T_world_body, inv_T(T[0]) @ T, atol=1e-6)
    np.testing.assert_allclose(tiny_seq.calib.T_cam0_imu, synthetic_T_cam0_imu(), atol=1e-12)
    np.testing.assert_allclose(tiny_seq.calib.K, TINY.camera.K)
    np.testing.assert_array_equal(tiny_seq.imu.accel_mps2, scene.accel_mps2)
    np.testing.assert_allclose(tiny_seq.gps.p_enu_m, scene.motion.T_level_imu[:, :3, 3],
                               atol=1e-6)


def _backproject(K: np.ndarray, uv: np.ndarray, z: np.ndarray) -> np.ndarray:
    return np.column_stack([(uv[:, 0] - K[0, 2]) / K[0, 0] * z,
                            (uv[:, 1] - K[1, 2]) / K[1, 1] * z, z])


def _project(K: np.ndarray, X: np.ndarray) -> np.ndarray:
    x = X @ K.T
    return x[:, :2] / x[:, 2:3]


def _photometric_error(img0: np.ndarray, img1: np.ndarray, uv0: np.ndarray,
                       uv1: np.ndarray) -> float:
    h, w = img1.shape
    ok = (uv1[:, 0] > 1) & (uv1[:, 0] < w - 2) & (uv1[:, 1] > 1) & (uv1[:, 1] < h - 2)
    a = img0[uv0[ok, 1].astype(int), uv0[ok, 0].astype(int)].astype(float)
    b = map_coordinates(img1.astype(float), [uv1[ok, 1], uv1[ok, 0]], order=1)
    assert ok.sum() > 200
    return float(np.median(np.abs(a - b)))


#: A tiny drive with every realism option: road grades, banking, frame-time jitter, an IMU grade.
REAL = TINY.with_parts(route={"max_grade_pct": 6.0, "max_bank_pct": 5.0},
                       camera={"frame_jitter_std_s": 0.004}, imu={"grade": "tactical_mems"},
                       geo={"drive": "0008"})


@pytest.fixture(scope="module")
def real_seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    return load_synthetic(tmp_path_factory.mktemp("real"), REAL, TINY_SEED)


def test_images_show_world_points_where_ground_truth_projects_them(tiny_seq: Sequence) -> None:
    """Depth of the rendered frame 0 -> 3-D points; the loaded ground truth and K must bring
    them to the pixels of later frames (and of cam1) that show the same texture."""
    _check_image_geometry(tiny_seq, TINY)


def test_terrain_and_jitter_images_match_the_camera_time_ground_truth(real_seq: Sequence) -> None:
    """The same check on hilly, banked ground with jittered camera times: the ground truth the
    loader returns is the pose at each image's own timestamp."""
    scene = synthetic_scene(REAL, np.random.default_rng(TINY_SEED))
    assert scene.world.terrain is not None
    np.testing.assert_allclose(real_seq.t_s, scene.t_cam_s - scene.t_cam_s[0], atol=1e-8)
    T = scene.T_level_cam0
    np.testing.assert_allclose(real_seq.ground_truth.T_world_body, inv_T(T[0]) @ T, atol=1e-6)
    _check_image_geometry(real_seq, REAL)


def test_a_frame_range_of_a_jittered_drive_keeps_camera_time_truth(real_seq: Sequence) -> None:
    cache = Path(real_seq.source).parent.parent
    part = load_synthetic(cache, REAL, TINY_SEED, first=2, last=17, step=3)
    T = synthetic_scene(REAL, np.random.default_rng(TINY_SEED)).T_level_cam0[2:18:3]
    np.testing.assert_allclose(part.ground_truth.T_world_body, inv_T(T[0]) @ T, atol=1e-6)
    assert part.fingerprint != real_seq.fingerprint


def _check_image_geometry(tiny_seq: Sequence, params: SyntheticParams) -> None:
    scene = synthetic_scene(params, np.random.default_rng(TINY_SEED))
    _, _, depth0 = render_stereo(scene, 0)
    rng = np.random.default_rng(0)
    h, w = depth0.shape
    uv0 = np.column_stack([rng.integers(2, w - 2, 3000), rng.integers(2, h - 2, 3000)])
    z = depth0[uv0[:, 1], uv0[:, 0]]
    keep = np.isfinite(z) & (z < 80)
    uv0, z = uv0[keep], z[keep]
    K, gt = tiny_seq.calib.K, tiny_seq.ground_truth.T_world_body
    X0 = _backproject(K, uv0.astype(float), z)
    img0 = tiny_seq.frames.left(0)
    moved = np.linalg.norm(gt[-1, :3, 3])
    assert moved > 0.3
    for j in (10, params.route.n_frames - 1):
        T_j0 = inv_T(gt[j]) @ gt[0]
        uvj = _project(K, X0 @ T_j0[:3, :3].T + T_j0[:3, 3])
        err = _photometric_error(img0, tiny_seq.frames.left(j), uv0, uvj)
        control = _photometric_error(img0, tiny_seq.frames.left(j), uv0, uvj + [2.5, 2.5])
        # measured: err 1.61-1.82, control at least 5.9x err
        assert err < 2.3 and control > 4.7 * err, (j, err, control)
    X1 = X0 - [tiny_seq.calib.baseline_m, 0.0, 0.0]
    uv1 = _project(K, X1)
    np.testing.assert_allclose(uv1[:, 1], uv0[:, 1])
    err = _photometric_error(img0, tiny_seq.frames.right(0), uv0, uv1)
    control = _photometric_error(img0, tiny_seq.frames.right(0), uv0, uv1 + [2.5, 0.0])
    assert err < 1.8 and control > 4.5 * err, (err, control)  # 1.25-1.37, 5.6x


def test_motion_is_car_like() -> None:
    m = simulate_motion(NO_IMAGES, np.random.default_rng(0))
    speed = np.linalg.norm(m.v_level_mps, axis=1)
    dt = 1.0 / NO_IMAGES.route.rate_hz
    assert len(m.t_s) == 300 and speed.max() <= 15.0 and speed.max() > 8.0
    rest = speed < 1e-6
    assert rest[: int(2.9 / dt)].all()  # starts with ~3 s at rest
    mid = rest[int(5 / dt):]
    assert mid.sum() * dt >= 2.0 and not rest[-1]  # stands still some seconds, then leaves
    assert np.abs(np.degrees(m.rpy_rad[:, :2])).max() < 3.0  # small pitch and roll
    assert np.ptp(np.unwrap(m.rpy_rad[:, 2])) > 0.3  # it turns
    lat_accel = np.abs(speed * m.omega_imu_radps[:, 2])
    assert lat_accel.max() < 4.5
    np.testing.assert_allclose(m.T_level_imu[0], np.diag([1.0, 1, 1, 1]) @ m.T_level_imu[0])
    np.testing.assert_allclose(m.T_level_imu[:, :3, 3][0], 0.0)


def _assert_imu_matches_motion(scene, dt: float) -> None:  # noqa: ANN001 - SyntheticScene
    """The gyro reproduces the attitude increments (``R_k^T R_k+1 = exp(mean rate dt)``), the
    accelerometer with gravity the position's second difference."""
    T = scene.motion.T_level_imu
    R, p = T[:, :3, :3], T[:, :3, 3]
    dphi = so3_log(np.swapaxes(R[:-1], 1, 2) @ R[1:])
    w_mid = 0.5 * (scene.gyro_radps[:-1] + scene.gyro_radps[1:])
    assert np.abs(dphi - w_mid * dt).max() < 2e-4
    g = np.array([0, 0, -GRAVITY_MPS2])
    a_meas = np.einsum("nij,nj->ni", R, scene.accel_mps2) + g
    a_fd = (p[2:] - 2 * p[1:-1] + p[:-2]) / dt**2
    assert np.abs(a_meas[1:-1] - a_fd).max() < 0.0056  # 0.0045 m/s^2


def test_noise_free_imu_is_consistent_with_the_trajectory() -> None:
    scene = synthetic_scene(NOISE_FREE, np.random.default_rng(1))
    T = scene.motion.T_level_imu
    R = T[:, :3, :3]
    _assert_imu_matches_motion(scene, 1.0 / NOISE_FREE.route.rate_hz)
    np.testing.assert_allclose(scene.accel_mps2[0], R[0].T @ [0, 0, GRAVITY_MPS2], atol=1e-12)


def test_imu_errors_have_the_configured_size() -> None:
    a = synthetic_scene(NO_IMAGES, np.random.default_rng(2))
    b = synthetic_scene(NOISE_FREE, np.random.default_rng(2))
    da, dg = a.accel_mps2 - b.accel_mps2, a.gyro_radps - b.gyro_radps
    assert np.std(da - da.mean(0)) == pytest.approx(NO_IMAGES.imu.accel_noise_std_mps2, rel=0.15)
    assert np.std(dg - dg.mean(0)) == pytest.approx(NO_IMAGES.imu.gyro_noise_std_radps, rel=0.15)
    assert np.abs(da.mean(0)).max() < 5 * NO_IMAGES.imu.accel_bias_mps2
    assert np.linalg.norm(a.accel_mps2[:20].mean(0)) == pytest.approx(9.81, abs=0.3)


@pytest.mark.parametrize("grade_pct", [0.0, 6.0])
def test_oxts_only_drive(tmp_path: Path, grade_pct: float) -> None:
    p = NO_IMAGES.with_parts(route={"n_frames": 40, "rest_start_s": 1.0,
                                    "max_grade_pct": grade_pct, "max_bank_pct": grade_pct})
    generate_drive(tmp_path, p, np.random.default_rng(3))
    geo = p.geo
    seq = load_kitti_raw(tmp_path, geo.date, geo.drive)
    scene = synthetic_scene(p, np.random.default_rng(3))
    assert seq.frames is None and seq.ground_truth.world == "level"
    np.testing.assert_allclose(seq.ground_truth.T_world_body, scene.motion.T_level_imu,
                               atol=1e-6)
    rec = kitti.read_oxts(tmp_path / geo.date / f"{geo.date}_drive_{geo.drive}_sync" / "oxts")
    np.testing.assert_allclose(rec[:, [7, 6, 10]], scene.motion.v_level_mps)
    np.testing.assert_allclose(rec[0, :3],
                               [geo.origin_lat_deg, geo.origin_lon_deg, geo.origin_alt_m])


def test_full_size_frames_suit_stereo_and_feature_matching() -> None:
    """KITTI-size frames: SGBM disparity matches the true depth and ORB matches between
    consecutive frames agree with the true motion (what stereo VO needs)."""
    import cv2

    params = SyntheticParams()
    p = params.camera
    scene = synthetic_scene(params, np.random.default_rng(0))
    k = 150  # driving at speed
    assert np.linalg.norm(scene.motion.v_level_mps[k]) > 5.0
    rng = np.random.default_rng(1)
    l0, r0, depth0 = render_stereo(scene, k)
    l1, _, _ = render_stereo(scene, k + 1)
    L0, R0, L1 = (np.clip(np.rint(255 * x + rng.normal(0, 1, x.shape)), 0, 255)
                  .astype(np.uint8) for x in (l0, r0, l1))
    sgbm = cv2.StereoSGBM_create(0, 128, 5, P1=200, P2=800, uniquenessRatio=10)
    disp = sgbm.compute(L0, R0).astype(np.float32) / 16
    true_disp = p.fx_px * p.baseline_m / depth0
    valid = (disp > 1) & (true_disp < 127)
    assert valid.mean() > 0.6
    assert np.median(np.abs(disp - true_disp)[valid]) < 0.26  # 0.205 px
    orb = cv2.ORB_create(1500)
    k0, d0 = orb.detectAndCompute(L0, None)
    k1, d1 = orb.detectAndCompute(L1, None)
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(d0, d1)
    uv0 = np.array([k0[m.queryIdx].pt for m in matches])
    uv1 = np.array([k1[m.trainIdx].pt for m in matches])
    z = depth0[np.rint(uv0[:, 1]).astype(int), np.rint(uv0[:, 0]).astype(int)]
    T_10 = inv_T(scene.T_level_cam0[k + 1]) @ scene.T_level_cam0[k]
    fin = np.isfinite(z)  # keypoints on the sky have no depth: counted as wrong
    X = _backproject(p.K, uv0[fin], z[fin])
    pred = _project(p.K, X @ T_10[:3, :3].T + T_10[:3, 3])
    good = np.linalg.norm(pred - uv1[fin], axis=1) < 2.0
    assert len(matches) > 500 and good.sum() > 0.7 * len(matches)


# ------------------------------------------------------------------ realism options
HILLY = NOISE_FREE.with_parts(route={"n_frames": 900, "legs": 3, "max_grade_pct": 6.0,
                                      "max_bank_pct": 5.0, "max_speed_mps": 14.0})


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_road_grades_stay_within_the_bound_and_reach_it(seed: int) -> None:
    m = simulate_motion(HILLY, np.random.default_rng(seed))
    v = m.v_level_mps
    speed = np.hypot(v[:, 0], v[:, 1])
    moving = speed > 0.5
    grade = v[moving, 2] / speed[moving]
    assert np.abs(grade).max() <= 0.06 + 1e-9
    assert np.abs(grade).max() > 0.025  # the drive does climb and descend
    # pitch follows the grade (nose up uphill), within the small suspension terms
    pitch = m.rpy_rad[moving, 1]
    assert np.abs(pitch + np.arctan(grade)).max() < np.radians(1.5)
    # banked curves: against the same drive unbanked, the car leans into each turn (roll
    # against the sign of the yaw rate), by at most atan(5 %)
    flat = simulate_motion(HILLY.with_parts(route={"max_bank_pct": 0.0}),
                           np.random.default_rng(seed))
    bank = m.rpy_rad[:, 0] - flat.rpy_rad[:, 0]
    turning = np.abs(m.omega_imu_radps[:, 2]) > 0.1
    assert turning.sum() > 50
    assert np.all(np.sign(bank[turning]) == -np.sign(m.omega_imu_radps[turning, 2]))
    assert np.abs(bank).max() <= np.arctan(0.05) + 1e-12
    assert np.abs(bank).max() > 0.5 * np.arctan(0.05)
    stops = (speed < 1e-6)[int(5 * HILLY.route.rate_hz):]
    assert stops.sum() / HILLY.route.rate_hz > 4.0  # it stops between legs


def test_noise_free_imu_is_consistent_with_grades_and_banking() -> None:
    """Integration check of the default test, on hilly banked ground: the gyro reproduces the
    attitude increments, the accelerometer (with gravity) the position's second difference."""
    scene = synthetic_scene(HILLY, np.random.default_rng(4))
    dt = 1.0 / HILLY.route.rate_hz
    p = scene.motion.T_level_imu[:, :3, 3]
    assert np.ptp(p[:, 2]) > 1.0
    _assert_imu_matches_motion(scene, dt)
    np.testing.assert_allclose(np.diff(p[:, 2]) / dt,
                               0.5 * (scene.motion.v_level_mps[1:, 2]
                                      + scene.motion.v_level_mps[:-1, 2]), atol=1.1e-4)


def test_dead_reckoning_the_noise_free_imu_follows_the_hilly_truth() -> None:
    """Strapdown integration at the IMU's 10 Hz (trapezoid on rates and accelerations) from
    the true start stays on the true trajectory over 90 s and 0.5 km of hills, banked turns
    and stops; what is left is the 10 Hz discretisation (measured 1.67 m, 0.0129 deg with
    seed 4; flat ground 1.37 m, 0.0098 deg)."""
    from odofuse.core.geometry import so3_exp

    scene = synthetic_scene(HILLY, np.random.default_rng(4))
    T, dt = scene.motion.T_level_imu, 1.0 / HILLY.route.rate_hz
    R, p, v = T[0, :3, :3].copy(), T[0, :3, 3].copy(), scene.motion.v_level_mps[0].copy()
    g = np.array([0.0, 0.0, -GRAVITY_MPS2])
    a = R @ scene.accel_mps2[0] + g
    p_err, r_err = 0.0, 0.0
    for k in range(len(T) - 1):
        R = R @ so3_exp(0.5 * (scene.gyro_radps[k] + scene.gyro_radps[k + 1]) * dt)
        a_next = R @ scene.accel_mps2[k + 1] + g
        v_next = v + 0.5 * (a + a_next) * dt
        p, v, a = p + 0.5 * (v + v_next) * dt, v_next, a_next
        p_err = max(p_err, float(np.linalg.norm(p - T[k + 1, :3, 3])))
        r_err = max(r_err, float(np.linalg.norm(so3_log(R.T @ T[k + 1, :3, :3]))))
    assert p_err < 2.1 and np.degrees(r_err) < 0.016


@pytest.mark.parametrize("grade", sorted(IMU_GRADES))
def test_imu_grade_errors_have_the_datasheet_size(grade: str) -> None:
    clean = synthetic_scene(NOISE_FREE, np.random.default_rng(2))
    noisy = synthetic_scene(NOISE_FREE.with_parts(imu={"grade": grade}), np.random.default_rng(2))
    np.testing.assert_array_equal(noisy.motion.T_level_imu, clean.motion.T_level_imu)
    g = IMU_GRADES[grade]
    dt = 1.0 / NOISE_FREE.route.rate_hz
    for meas, ref, density in ((noisy.accel_mps2, clean.accel_mps2,
                                g.accel_density_mps2_per_sqrt_hz),
                               (noisy.gyro_radps, clean.gyro_radps,
                                g.gyro_density_radps_per_sqrt_hz)):
        err = meas - ref
        # successive differences cancel the slow bias: std = sqrt(2) x the white part
        white = np.std(np.diff(err, axis=0)) / np.sqrt(2)
        assert white == pytest.approx(density_to_sample_std(density, dt), rel=0.12)


def test_frame_jitter_moves_camera_times_only(tmp_path: Path) -> None:
    p = TINY.with_parts(route={"n_frames": 12}, camera={"frame_jitter_std_s": 0.003})
    generate_drive(tmp_path, p, np.random.default_rng(7))
    date, rate_hz = p.geo.date, p.route.rate_hz
    drive = tmp_path / date / f"{date}_drive_{p.geo.drive}_sync"
    t_cam_ns = kitti.read_raw_timestamps_ns(drive / "image_00" / "timestamps.txt")
    t_imu_ns = kitti.read_raw_timestamps_ns(drive / "oxts" / "timestamps.txt")
    t_cam, t_imu = (t_cam_ns - t_imu_ns[0]) * 1e-9, (t_imu_ns - t_imu_ns[0]) * 1e-9
    np.testing.assert_allclose(np.diff(t_imu), 1.0 / rate_hz, atol=1e-8)  # IMU at its rate
    jit = t_cam - t_imu
    assert 0.0005 < np.std(jit) < 0.008 and np.abs(jit).max() <= 0.25 / rate_hz + 1e-9
    assert (drive / CAMERA_POSES_FILE).is_file()
    plain = p.with_parts(camera={"frame_jitter_std_s": 0.0})
    generate_drive(tmp_path / "plain", plain, np.random.default_rng(7))
    assert not (tmp_path / "plain" / date / drive.name / CAMERA_POSES_FILE).exists()
    # the OXTS records (truth at the OXTS times, IMU readings) do not depend on the jitter
    a = kitti.read_oxts(drive / "oxts")
    b = kitti.read_oxts(tmp_path / "plain" / date / drive.name / "oxts")
    np.testing.assert_array_equal(a, b)


def test_raw_loader_truth_is_at_the_camera_times(tmp_path: Path) -> None:
    # the raw loader interpolates the OXTS poses to the images' times: on a jittered drive
    # that is the renderer's own camera-time truth (poses_cam0.txt) to a fraction of a mm,
    # while the OXTS record of the same frame is mm off
    p = TINY.with_parts(route={"n_frames": 40}, camera={"frame_jitter_std_s": 0.003})
    generate_drive(tmp_path, p, np.random.default_rng(7))
    generate_drive(tmp_path / "plain", p.with_parts(camera={"frame_jitter_std_s": 0.0}),
                   np.random.default_rng(7))
    date, name = p.geo.date, p.geo.drive
    drive = tmp_path / date / f"{date}_drive_{name}_sync"
    exact = kitti.read_poses(drive / CAMERA_POSES_FILE)[:, :3, 3]
    interp = load_kitti_raw(tmp_path, date, name).require_ground_truth()
    nearest = load_kitti_raw(tmp_path / "plain", date, name).require_ground_truth()

    def rms(gt: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum((gt[:, :3, 3] - exact) ** 2, axis=1))))

    # measured: 0.47 mm against 5.5 mm (0.085x)
    assert rms(interp.T_world_body) < 0.11 * rms(nearest.T_world_body), (
        rms(interp.T_world_body), rms(nearest.T_world_body))


@pytest.mark.parametrize(("part", "field", "value"), [
    ("imu", "grade", "mems9000"),
    ("route", "max_grade_pct", -1.0),
    ("route", "max_bank_pct", 40.0),
    ("camera", "frame_jitter_std_s", 0.5),
    ("imu", "bias_tau_s", 0.0),
    ("imu", "bias_tau_s", float("inf")),
    ("route", "legs", 0),
    ("route", "n_frames", 1),
    ("camera", "texture_size_px", 100),
    ("camera", "baseline_m", 0.0),
    ("imu", "accel_noise_std_mps2", -0.1),
])
def test_bad_settings_name_the_full_key(part: str, field: str, value: object) -> None:
    """An out-of-range value raises ConfigError naming dataset.synthetic.<part>.<field>."""
    key = f"dataset.synthetic.{part}.{field}"
    with pytest.raises(ConfigError, match=key.replace(".", r"\.") + ": must be"):
        NO_IMAGES.with_parts(**{part: {field: value}})


def test_long_preset_is_a_long_drive_with_turns_stops_and_grades() -> None:
    """``dataset=synthetic_long``: >= 2 km, several stops and turns, grades near 6 % (the
    motion only; the rendered drive is generated by the pipeline)."""
    from odofuse.pipeline.presets import synthetic_preset

    params = synthetic_preset("synthetic_long")
    m = simulate_motion(params, np.random.default_rng(0))
    p = m.T_level_imu[:, :3, 3]
    assert np.linalg.norm(np.diff(p, axis=0), axis=1).sum() >= 2000.0
    speed = np.hypot(m.v_level_mps[:, 0], m.v_level_mps[:, 1])
    rest = speed < 1e-6
    starts = np.flatnonzero(rest[:-1] & ~rest[1:])
    assert len(starts) >= 5  # leaves the start and 4 stops
    assert np.ptp(np.unwrap(m.rpy_rad[:, 2])) > 1.0
    grade = m.v_level_mps[speed > 0.5, 2] / speed[speed > 0.5]
    assert 0.03 < np.abs(grade).max() <= 0.06 + 1e-9
    assert params.imu.grade in IMU_GRADES and params.camera.frame_jitter_std_s > 0
