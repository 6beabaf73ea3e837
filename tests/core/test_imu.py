"""IMU dead reckoning: synthetic strapdown checks, rest/bias, initial state, real KITTI drives."""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geometry import (
    make_T,
    rot_from_rpy,
    rpy_from_rot,
    so3_exp,
    so3_log,
    wrap_angle,
)
from odofuse.core.gnss import GpsParams, simulate_gps
from odofuse.core.imu import (
    ImuBias,
    ImuParams,
    InitialState,
    dead_reckon,
    detect_rest_interval,
    estimate_bias,
    hold_filled_samples,
    initial_fixes,
    initial_state,
    integrate_imu,
    level_attitude,
    rest_interval_from_seconds,
    run_dead_reckoning,
)
from odofuse.core.types import GpsFixes, ImuSamples, Trajectory
from odofuse.errors import ConfigError, FusionError, MissingDataError

G = 9.81
#: the in-motion fit over 15 s, as for the models that fuse GPS (imu.fused_align_window_s)
ALIGN_15S = ImuParams(align_window_s=15.0)
E_UP = np.array([0.0, 0.0, 1.0])


# --- real data helper (also used by test_gnss / test_sigma) ---------------------------------


@dataclass(frozen=True)
class RawDrive:
    imu: ImuSamples
    gps: GpsFixes
    ground_truth: Trajectory  # T_level_imu
    v_enu_mps: np.ndarray


def _private_parser(root: Path, date: str, drive: str) -> RawDrive:
    """Fallback OXTS reader (devkit Mercator) for when the data layer cannot be imported."""
    oxts = root / "raw" / date / f"{date}_drive_{drive}_sync" / "oxts"
    rec = np.array([np.loadtxt(f) for f in sorted((oxts / "data").glob("*.txt"))])
    t = []
    for line in (oxts / "timestamps.txt").read_text().split("\n"):
        if line.strip():
            h, m, s = line.split()[1].split(":")
            t.append(int(h) * 3600 + int(m) * 60 + float(s))
    t_s = np.array(t) - t[0]
    lat, lon = np.radians(rec[:, 0]), np.radians(rec[:, 1])
    er, scale = 6378137.0, np.cos(lat[0])
    p = np.stack([scale * er * lon, scale * er * np.log(np.tan(np.pi / 4 + lat / 2)), rec[:, 2]],
                 axis=1)
    p -= p[0]
    gt = Trajectory(t_s, make_T(rot_from_rpy(*rec[:, 3:6].T), p), "level", "imu")
    return RawDrive(ImuSamples(t_s, rec[:, 11:14], rec[:, 17:20]),
                    GpsFixes(t_s, rec[:, :3], p), gt, rec[:, [7, 6, 10]])


@lru_cache(maxsize=4)
def _load_cached(root: str, date: str, drive: str) -> RawDrive:
    try:
        from odofuse.data.loaders import load_kitti_raw
    except ImportError:  # data layer still being written
        return _private_parser(Path(root), date, drive)
    seq = load_kitti_raw(Path(root) / "raw", date, drive)
    return RawDrive(seq.imu, seq.gps, seq.ground_truth, np.asarray(seq.oxts.v_enu_mps))


def load_raw(kitti_root: Path, date: str, drive: str) -> RawDrive:
    """IMU, true GPS, ground truth ``T_level_imu`` and OXTS velocity of a raw drive."""
    return _load_cached(str(kitti_root), date, drive)


def error_at_m(traj: Trajectory, gt: Trajectory, t_s: float) -> float:
    j = int(np.argmin(np.abs(gt.t_s - t_s)))
    return float(np.linalg.norm(traj.p_world_m[j] - gt.p_world_m[j]))


# --- synthetic IMU ------------------------------------------------------------------------


def _imu_from_world(t_s, R_level_imu, a_level_mps2, w_body_radps) -> ImuSamples:
    """Ideal specific force and rate of a body with attitude R, level acceleration a."""
    f = np.einsum("nji,nj->ni", R_level_imu, a_level_mps2 + G * E_UP)
    return ImuSamples(t_s, f, w_body_radps)


def test_params_validate_and_name_the_key() -> None:
    with pytest.raises(ConfigError, match=r"imu\.bias.*rest, none"):
        ImuParams(bias="mean")
    with pytest.raises(ConfigError, match=r"imu\.init_source"):
        ImuParams(init_source="oracle")
    with pytest.raises(ConfigError, match=r"imu\.integration"):
        ImuParams(integration="rk4")
    with pytest.raises(ConfigError, match=r"imu\.rest_s"):
        ImuParams(rest_s=-1.0)
    assert ImuParams().init_source == "gps"


def test_initial_state_validates() -> None:
    with pytest.raises(FusionError):
        InitialState(np.zeros(3), np.zeros(3), 2 * np.eye(3), "rest")
    with pytest.raises(FusionError):
        InitialState(np.zeros(2), np.zeros(3), np.eye(3), "rest")


def test_one_step_at_rest_stays_put() -> None:
    imu = ImuSamples([0.0, 0.1], [[0, 0, G], [0, 0, G]], np.zeros((2, 3)))
    init = InitialState(np.array([1.0, 2.0, 3.0]), np.zeros(3), np.eye(3), "rest")
    traj = dead_reckon(imu, init, np.zeros(3), np.zeros(3), ImuParams())
    np.testing.assert_allclose(traj.T_world_body[1], traj.T_world_body[0], atol=1e-15)
    assert (traj.world, traj.body) == ("level", "imu")


def test_tilted_rest_stays_put_for_a_minute() -> None:
    rng = np.random.default_rng(0)
    R0 = rot_from_rpy(*rng.uniform(-0.3, 0.3, 3))[0]
    n = 601
    t = np.arange(n) * 0.1
    imu = _imu_from_world(t, np.tile(R0, (n, 1, 1)), np.zeros((n, 3)), np.zeros((n, 3)))
    init = InitialState(np.zeros(3), np.zeros(3), R0, "rest")
    traj = dead_reckon(imu, init, np.zeros(3), np.zeros(3), ImuParams())
    assert np.abs(traj.p_world_m).max() < 1e-9


def test_constant_rate_attitude_is_exact() -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        w = rng.normal(scale=0.3, size=3)
        R0 = so3_exp(rng.normal(size=3))
        t = np.sort(rng.uniform(0, 20, 200))  # irregular steps
        R, _, _ = integrate_imu(t, np.zeros((200, 3)), np.tile(w, (200, 1)), R0, np.zeros(3),
                                np.zeros(3), gravity_mps2=0.0)
        expected = R0 @ so3_exp(np.outer(t - t[0], w))
        assert np.abs(R - expected).max() < 1e-9


def test_samples_of_n_records_keep_the_record_level_trapezoid() -> None:
    # a yaw rate ramping at 0.05 rad/s^2, logged as the mean over the 0.1 s before each
    # record (KITTI's synced OXTS rates); a frame every 3 records carries the mean of its 3
    from odofuse.data.loaders.frame_imu import interval_means

    t = np.round(np.arange(0.0, 6.0 + 1e-9, 0.1), 9)
    w = np.zeros((len(t), 3))
    w[:, 2] = 0.05 * (t - 0.05)
    zeros = np.zeros((len(t), 3))
    R1, _, _ = integrate_imu(t, zeros, w, np.eye(3), np.zeros(3), np.zeros(3), 0.0)
    idx = np.arange(0, len(t), 3)
    w3 = interval_means(w, idx)
    R3, _, _ = integrate_imu(t[idx], zeros[idx], w3, np.eye(3), np.zeros(3), np.zeros(3), 0.0,
                             records_per_sample=3)
    lagged, _, _ = integrate_imu(t[idx], zeros[idx], w3, np.eye(3), np.zeros(3), np.zeros(3),
                                 0.0)
    yaw = [float(so3_log(R[1].T @ R[-1])[2]) for R in (R1[idx], R3, lagged)]
    assert yaw[1] == pytest.approx(yaw[0], rel=1e-9)  # both lag the rates by 0.05 s
    assert yaw[0] - yaw[2] == pytest.approx(0.05 * 0.1 * 5.7, rel=1e-6)  # 0.15 s, not 0.05


def test_constant_acceleration_integrates_to_the_parabola() -> None:
    rng = np.random.default_rng(2)
    for _ in range(5):
        a = rng.normal(size=3)
        v0 = rng.normal(scale=5.0, size=3)
        R0 = so3_exp(rng.normal(size=3))
        n = 101
        t = np.arange(n) * 0.1
        imu = _imu_from_world(t, np.tile(R0, (n, 1, 1)), np.tile(a, (n, 1)), np.zeros((n, 3)))
        init = InitialState(np.zeros(3), v0, R0, "rest")
        traj = dead_reckon(imu, init, np.zeros(3), np.zeros(3), ImuParams())
        expected = v0 * t[:, None] + 0.5 * a * t[:, None] ** 2
        np.testing.assert_allclose(traj.p_world_m, expected, atol=1e-9)
        # the thesis's p += v dt is off by 0.5 a dt t
        thesis = dead_reckon(imu, init, np.zeros(3), np.zeros(3),
                             ImuParams(integration="thesis"))
        np.testing.assert_allclose(thesis.p_world_m - expected,
                                   0.5 * a * 0.1 * t[:, None], atol=1e-9)


def test_constant_turn_rate_integrates_to_the_circle() -> None:
    """Car at constant speed and yaw rate: body accel (0, v w, g), rate (0, 0, w)."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        v, w = rng.uniform(5, 20), rng.uniform(-0.3, 0.3)
        yaw0 = rng.uniform(-np.pi, np.pi)
        n = 301
        t = np.arange(n) * 0.1  # 30 s at 10 Hz
        f = np.tile([0.0, v * w, G], (n, 1))
        imu = ImuSamples(t, f, np.tile([0.0, 0.0, w], (n, 1)))
        R0 = rot_from_rpy(0.0, 0.0, yaw0)[0]
        init = InitialState(np.zeros(3), R0 @ [v, 0, 0], R0, "rest")
        traj = dead_reckon(imu, init, np.zeros(3), np.zeros(3), ImuParams())
        local = np.stack([v / w * np.sin(w * t), v / w * (1 - np.cos(w * t)), 0 * t], axis=1)
        expected = local @ R0.T
        err = np.linalg.norm(traj.p_world_m - expected, axis=1)
        path_m = v * t[-1]
        assert err.max() < 6e-5 * path_m  # 10 Hz trapezoid: O(dt^2) per unit time; 4.8e-5
        yaw = rpy_from_rot(traj.R_world_body)[:, 2]
        assert np.abs(wrap_angle(yaw - yaw0 - w * t)).max() < 1e-9


def test_biases_are_removed() -> None:
    rng = np.random.default_rng(4)
    n = 200
    t = np.arange(n) * 0.1
    b_a, b_g = rng.normal(scale=0.1, size=3), rng.normal(scale=0.01, size=3)
    imu = ImuSamples(t, np.tile([0, 0, G], (n, 1)) + b_a, np.tile(b_g, (n, 1)))
    init = InitialState(np.zeros(3), np.zeros(3), np.eye(3), "rest")
    clean = dead_reckon(imu, init, b_a, b_g, ImuParams())
    raw = dead_reckon(imu, init, np.zeros(3), np.zeros(3), ImuParams())
    assert np.abs(clean.p_world_m).max() < 1e-9
    assert np.abs(raw.p_world_m).max() > 180.0  # 227 m


def test_dead_reckoning_is_fast() -> None:
    rng = np.random.default_rng(5)
    n = 10_000
    imu = ImuSamples(np.arange(n) * 0.01, rng.normal(size=(n, 3)) + [0, 0, G],
                     rng.normal(scale=0.1, size=(n, 3)))
    init = InitialState(np.zeros(3), np.zeros(3), np.eye(3), "rest")
    t0 = time.perf_counter()
    dead_reckon(imu, init, np.zeros(3), np.zeros(3), ImuParams())
    assert time.perf_counter() - t0 < 1.0  # typically ~0.03 s


# --- rest, levelling, bias ----------------------------------------------------------------


def _rest_then_drive(rest_s: float, rng: np.random.Generator, n: int = 300) -> ImuSamples:
    t = np.arange(n) * 0.1
    f = np.tile([0.0, 0.0, G], (n, 1)) + rng.normal(scale=0.01, size=(n, 3))
    w = rng.normal(scale=3e-4, size=(n, 3))
    moving = t >= rest_s
    f[moving] += rng.normal(scale=0.5, size=(moving.sum(), 3)) + [1.0, 0.0, 0.0]
    w[moving] += rng.normal(scale=0.02, size=(moving.sum(), 3))
    return ImuSamples(t, f, w)


def test_detect_rest_interval() -> None:
    rng = np.random.default_rng(6)
    imu = _rest_then_drive(7.0, rng)
    i0, i1 = detect_rest_interval(imu)
    assert i0 == 0 and 6.0 <= imu.t_s[i1 - 1] < 7.0
    moving = _rest_then_drive(0.0, rng)
    assert detect_rest_interval(moving) is None
    assert rest_interval_from_seconds(imu, 2.0) == (0, 21)
    with pytest.raises(ConfigError, match=r"imu\.rest_s"):
        rest_interval_from_seconds(imu, 0.01)


def test_level_attitude_recovers_roll_pitch() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        rpy = rng.uniform([-0.5, -0.5, -np.pi], [0.5, 0.5, np.pi])
        R = rot_from_rpy(*rpy)[0]
        R_est = level_attitude(R.T @ (G * E_UP), yaw_rad=rpy[2])
        assert np.abs(R_est - R).max() < 1e-12


def test_estimate_bias_at_rest() -> None:
    rng = np.random.default_rng(8)
    R = rot_from_rpy(0.03, -0.02, 1.0)[0]
    b_g = np.array([1e-3, -2e-3, 5e-4])
    scale_err = 0.05  # accelerometer bias along gravity: observable
    n = 100
    f = np.tile(R.T @ ((G + scale_err) * E_UP), (n, 1)) + rng.normal(scale=1e-3, size=(n, 3))
    imu = ImuSamples(np.arange(n) * 0.1, f, b_g + rng.normal(scale=1e-5, size=(n, 3)))
    b_a, b_g_est, R0 = estimate_bias(imu, 0, n, G)
    # off by 8.2e-7 rad/s, 1.0e-4 m/s^2 and 1.8e-5 rad
    np.testing.assert_allclose(b_g_est, b_g, atol=1.1e-6)
    np.testing.assert_allclose(b_a, R.T @ (scale_err * E_UP), atol=1.3e-4)
    np.testing.assert_allclose(rpy_from_rot(R0)[0, :2], [0.03, -0.02], atol=2.3e-5)
    # thesis: level assumed, the tilt goes into the bias
    b_a_thesis, _, R_id = estimate_bias(imu, 0, n, G, level=False)
    np.testing.assert_allclose(b_a_thesis, f.mean(axis=0) - G * E_UP)
    np.testing.assert_array_equal(R_id, np.eye(3))
    with pytest.raises(FusionError):
        estimate_bias(imu, 5, 5)


# --- initial state ------------------------------------------------------------------------


def _straight_drive(speed_mps=12.0, yaw=0.7, n=300):
    t = np.arange(n) * 0.1
    R = rot_from_rpy(0.0, 0.0, yaw)[0]
    v = R @ [speed_mps, 0.0, 0.0]
    p = np.outer(t, v)
    imu = ImuSamples(t, np.tile([0, 0, G], (n, 1)), np.zeros((n, 3)))
    gps = GpsFixes(t, np.tile([49.0, 8.4, 100.0], (n, 1)), p)
    gt = Trajectory(t, make_T(np.tile(R, (n, 1, 1)), p), "level", "imu")
    return imu, gps, gt, v, R


def test_initial_state_from_gps_in_motion() -> None:
    imu, gps, _, v, R = _straight_drive()
    init = initial_state(imu, ImuParams(), gps=gps)
    assert init.source == "gps"
    np.testing.assert_allclose(init.v_level_mps, v, atol=1e-6)
    np.testing.assert_allclose(init.p_level_m, 0.0, atol=1e-6)
    assert np.abs(init.R_level_imu - R).max() < 1e-6
    noisy = simulate_gps(gps, GpsParams(), np.random.default_rng(0))
    # a 15 s fit, as for the models that fuse GPS (imu.fused_align_window_s)
    init_n = initial_state(imu, ImuParams(align_window_s=15.0), gps=noisy)
    assert np.linalg.norm(init_n.v_level_mps - v) < 0.19  # 0.145 m/s
    assert abs(wrap_angle(rpy_from_rot(init_n.R_level_imu)[0, 2] - 0.7)) < np.radians(0.038)


def test_initial_state_when_fixes_start_late_and_span_less_than_the_window() -> None:
    # KITTI 06 frames 0-50: fixes only from 1.2 s (filled records dropped), 3.9 s of them,
    # under the 4 s course window; the heading must still come from GPS, not default to 0
    imu, gps, _, v, R = _straight_drive(n=52)
    late = GpsFixes(gps.t_s[12:], gps.lla_deg_deg_m[12:], gps.p_enu_m[12:])
    init = initial_state(imu, ImuParams(course_window_s=4.0), gps=late)
    assert "heading from GPS course" in init.detail
    assert np.abs(init.R_level_imu - R).max() < 1e-6
    # the position at the first frame is extrapolated back from the first fixes
    np.testing.assert_allclose(init.p_level_m, 0.0, atol=1e-6)
    np.testing.assert_allclose(init.v_level_mps, v, atol=1e-6)


def test_hold_filled_samples() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(8) * 0.1
    acc, gyr = rng.standard_normal((8, 3)), rng.standard_normal((8, 3))
    imu = ImuSamples(t, acc, gyr)
    filled = np.array([1, 1, 0, 0, 1, 1, 0, 1], bool)
    out = hold_filled_samples(imu, filled)
    src = [2, 2, 2, 3, 3, 3, 6, 6]  # start: first real after; else the last real before
    np.testing.assert_array_equal(out.accel_mps2, acc[src])
    np.testing.assert_array_equal(out.gyro_radps, gyr[src])
    np.testing.assert_array_equal(out.t_s, t)
    assert hold_filled_samples(imu, np.zeros(8, bool)) is imu
    with pytest.raises(MissingDataError, match="every IMU record is filled"):
        hold_filled_samples(imu, np.ones(8, bool))
    with pytest.raises(FusionError, match="shape"):
        hold_filled_samples(imu, np.zeros(7, bool))


def test_initial_state_sources_and_missing_data() -> None:
    imu, gps, gt, v, R = _straight_drive()
    with pytest.raises(MissingDataError, match="GPS"):
        initial_state(imu, ImuParams())
    with pytest.raises(MissingDataError, match="ground-truth"):
        initial_state(imu, ImuParams(init_source="ground_truth"), gps=gps)
    s_gt = initial_state(imu, ImuParams(init_source="ground_truth"), ground_truth=gt)
    assert s_gt.source == "ground_truth"
    np.testing.assert_allclose(s_gt.v_level_mps, v, atol=1e-9)
    s_rest = initial_state(imu, ImuParams(init_source="rest"))
    assert s_rest.source == "rest" and not s_rest.v_level_mps.any()
    with pytest.raises(FusionError):
        bad = Trajectory(gt.t_s, gt.T_world_body, "cam0_first", "cam0")
        initial_state(imu, ImuParams(init_source="ground_truth"), ground_truth=bad)


def test_run_dead_reckoning_ignores_ground_truth_unless_asked() -> None:
    imu, gps, gt, _, _ = _straight_drive()
    wrong = Trajectory(gt.t_s, make_T(np.tile(np.eye(3), (len(gt), 1, 1)), gt.p_world_m + 100),
                       "level", "imu")
    a = run_dead_reckoning(imu, ImuParams(), gps=gps)
    b = run_dead_reckoning(imu, ImuParams(), gps=gps, ground_truth=wrong,
                           v_enu_mps=np.ones((len(gt), 3)))
    np.testing.assert_array_equal(a.trajectory.T_world_body, b.trajectory.T_world_body)
    assert a.init.source == "gps" and "rest: rejected" in a.bias_detail  # constant velocity
    np.testing.assert_allclose(a.trajectory.p_world_m, gt.p_world_m, atol=1e-6)


def test_a_model_without_gps_sees_only_the_first_align_window_of_fixes() -> None:
    """30 s of fixes: IMU alone's initial state (and so vision+IMU's) is made from the first
    ``imu.align_window_s`` (5 s) of them, and says so; the one of the models that fuse GPS
    may use more (its course heading reaches over ``heading_horizon_s``). A fix moved far
    away after the window changes nothing without GPS."""
    imu, gps, _, _, _ = _straight_drive()
    params = ImuParams()
    alone = run_dead_reckoning(imu, params, gps=gps)
    fused = run_dead_reckoning(imu, params, gps=gps, fuses_gps=True)
    assert params.align_window_s <= 5.0
    assert 0 < alone.init.gps_used_s <= params.align_window_s + 1e-9
    assert fused.init.gps_used_s > params.align_window_s + 1.0
    assert len(initial_fixes(imu, gps, 5.0)) == 51  # 0.0 to 5.0 s at 10 Hz
    p = gps.p_enu_m.copy()
    p[100:] += [500.0, -300.0, 20.0]  # from 10 s on
    moved = GpsFixes(gps.t_s, gps.lla_deg_deg_m, p)
    again = run_dead_reckoning(imu, params, gps=moved)
    np.testing.assert_array_equal(again.trajectory.T_world_body, alone.trajectory.T_world_body)
    moved_fused = run_dead_reckoning(imu, params, gps=moved, fuses_gps=True)
    assert not np.array_equal(moved_fused.trajectory.T_world_body, fused.trajectory.T_world_body)


# --- real KITTI drives --------------------------------------------------------------------


@pytest.mark.kitti
def test_rest_bias_correction_on_drive_0101(kitti_root) -> None:
    """0101 stands still ~8 s; the error 10 s after it starts moving, with and without. The
    initial state is the one of the models that fuse GPS: IMU alone's sees only the first
    5 s of fixes, all standing, so has no GPS course for its heading."""
    d = load_raw(kitti_root, "2011_09_26", "0101")
    i0, i1 = detect_rest_interval(d.imu)
    assert i0 == 0 and 6.5 < d.imu.t_s[i1 - 1] < 8.3
    speed = np.linalg.norm(d.v_enu_mps, axis=1)
    t_move = d.imu.t_s[np.argmax(speed > 0.1)]
    gps = simulate_gps(d.gps, GpsParams(), np.random.default_rng(0))

    def err(**kw) -> float:
        r = run_dead_reckoning(d.imu, ImuParams(**kw), gps=gps, fuses_gps=True)
        return error_at_m(r.trajectory, d.ground_truth, t_move + 10.0)

    ours = err()  # levelled; the rest biases lie within their noise (gyro d2 5.6): zero
    always = err(bias_test_prob=None)  # levelled, the rest biases subtracted all the same
    thesis = err(level=False, bias_test_prob=None)  # level assumed, mean at rest minus g e_z
    none = err(level=False, bias="none")  # no correction at all
    # measured: ours 1.10 m, always 0.843 m, thesis 2.23 m, none 72.7 m
    assert ours < 0.019 * none and always < 0.015 * none and thesis < 0.039 * none
    assert ours < 1.38 and always < 1.1


@pytest.mark.kitti
def test_drive_0020_starts_moving_and_uses_gps(kitti_root) -> None:
    d = load_raw(kitti_root, "2011_09_30", "0020")
    assert detect_rest_interval(d.imu) is None
    gps = simulate_gps(d.gps, GpsParams(), np.random.default_rng(0))
    r_gps = run_dead_reckoning(d.imu, ImuParams(), gps=gps, ground_truth=d.ground_truth)
    assert r_gps.init.source == "gps" and "no rest" in r_gps.bias_detail
    assert np.linalg.norm(r_gps.init.v_level_mps - d.v_enu_mps[0]) < 1.1  # 0.878 m/s
    r_gt = run_dead_reckoning(d.imu, ImuParams(init_source="ground_truth"),
                              ground_truth=d.ground_truth, v_enu_mps=d.v_enu_mps)
    assert r_gt.init.source == "ground_truth"
    np.testing.assert_allclose(r_gt.init.v_level_mps, d.v_enu_mps[0])
    for r in (r_gps, r_gt):  # measured: 5.96 / 0.246 m at 5 s, 15.5 / 0.270 m at 10 s
        assert error_at_m(r.trajectory, d.ground_truth, 5.0) < 7.5
        assert error_at_m(r.trajectory, d.ground_truth, 10.0) < 20.0


# --- in-motion alignment --------------------------------------------------------------------


def _accelerating_drive(rng: np.random.Generator, roll=0.02, pitch=-0.03, yaw=0.7,
                        v0_mps=7.0, accel_mps2=1.0, n=200, gps_sigma_m=1.5):
    """Straight, flat road; the car starts at ``v0_mps`` and accelerates at ``accel_mps2``.

    The IMU sits on the car with a known roll/pitch/yaw (constant); its readings are exact,
    the GPS fixes carry white noise of ``gps_sigma_m`` per axis.
    """
    t = np.arange(n) * 0.1
    R = rot_from_rpy(roll, pitch, yaw)[0]
    u = np.array([np.cos(yaw), np.sin(yaw), 0.0])  # direction of travel (level frame)
    p = np.outer(v0_mps * t + 0.5 * accel_mps2 * t**2, u)
    f = np.tile(R.T @ (accel_mps2 * u + G * E_UP), (n, 1))
    imu = ImuSamples(t, f, np.zeros((n, 3)))
    noisy = p + rng.standard_normal((n, 3)) * gps_sigma_m
    gps = GpsFixes(t, np.tile([49.0, 8.4, 100.0], (n, 1)), noisy)
    return imu, gps, R, v0_mps * u


def test_in_motion_alignment_recovers_roll_pitch() -> None:
    imu, gps, R, v0 = _accelerating_drive(np.random.default_rng(7))
    init = initial_state(imu, ALIGN_15S, gps=gps)
    assert "in-motion alignment" in init.detail
    rp_true = rpy_from_rot(R)[0, :2]
    err = np.abs(rpy_from_rot(init.R_level_imu)[0, :2] - rp_true)
    assert err.max() < np.radians(0.17), np.degrees(err)  # 0.131 deg
    assert np.linalg.norm(init.v_level_mps - v0) < 0.3
    assert abs(wrap_angle(rpy_from_rot(init.R_level_imu)[0, 2] - 0.7)) < np.radians(0.0054)
    assert init.yaw_sigma_rad is not None and init.yaw_sigma_rad < np.radians(0.4)  # 0.31
    # levelling alone reads the 1 m/s^2 acceleration as a 5.8 deg pitch-up
    lev = initial_state(imu, ImuParams(motion_align=False), gps=gps)
    assert abs(rpy_from_rot(lev.R_level_imu)[0, 1] - rp_true[1]) > np.radians(4)
    # and dead reckoning from the aligned start does not leak gravity
    params = ImuParams()
    dr = dead_reckon(imu, init, np.zeros(3), np.zeros(3), params)
    truth = np.outer(7.0 * imu.t_s + 0.5 * imu.t_s**2, [np.cos(0.7), np.sin(0.7), 0.0])
    assert np.linalg.norm(dr.p_world_m[-1] - truth[-1]) < 1.7  # 20 s, 280 m: 1.35 m


def test_in_motion_alignment_is_seeded_and_keeps_a_standing_start() -> None:
    imu_a, gps_a = _accelerating_drive(np.random.default_rng(3))[:2]
    imu_b, gps_b = _accelerating_drive(np.random.default_rng(3))[:2]
    a = initial_state(imu_a, ALIGN_15S, gps=gps_a)
    b = initial_state(imu_b, ALIGN_15S, gps=gps_b)
    np.testing.assert_array_equal(a.R_level_imu, b.R_level_imu)
    # a short drive that barely moves: the prior keeps the levelling (no noise fitted in)
    imu, gps, R, _ = _accelerating_drive(np.random.default_rng(4), v0_mps=0.1,
                                         accel_mps2=0.0, n=35)
    init = initial_state(imu, ALIGN_15S, gps=gps)
    err = np.abs(rpy_from_rot(init.R_level_imu)[0, :2] - rpy_from_rot(R)[0, :2])
    assert err.max() < np.radians(0.11), np.degrees(err)  # 0.086 deg


def test_dead_reckoning_states_the_rest_biases_it_subtracted() -> None:
    """``DeadReckoning.bias()`` hands the estimators the biases IMU alone subtracted and the
    seconds of rest they were averaged over; 0 s where no rest gave them."""
    rng = np.random.default_rng(11)
    imu = _rest_then_drive(7.0, rng)
    w = imu.gyro_radps + [2e-4, -1e-4, 3e-4]  # a gyro bias the rest interval measures
    imu = ImuSamples(imu.t_s, imu.accel_mps2, w)
    dr = run_dead_reckoning(imu, ImuParams(init_source="rest"))
    b = dr.bias()
    i0, i1 = dr.rest
    assert b.rest_s == pytest.approx(imu.t_s[i1 - 1] - imu.t_s[i0]) and 6.0 <= b.rest_s < 7.0
    np.testing.assert_allclose(b.gyro_radps, [2e-4, -1e-4, 3e-4], atol=1e-4)
    np.testing.assert_array_equal(b.gyro_radps, dr.gyro_bias_radps)
    none = run_dead_reckoning(imu, ImuParams(init_source="rest", bias="none")).bias()
    assert none.rest_s == 0.0 and not none.gyro_radps.any()
    moving = run_dead_reckoning(_rest_then_drive(0.0, rng), ImuParams(init_source="rest"))
    assert moving.rest is None and moving.bias().rest_s == 0.0


def test_rest_bias_is_kept_only_beyond_its_noise() -> None:
    """A rest bias within its own noise (the mean of white noise) is zero, one beyond it is
    kept with its std; ``bias_test_prob=None`` keeps every one (the thesis)."""
    kept_g, d2_g = 0, []
    for seed in range(100):
        imu = _rest_then_drive(7.0, np.random.default_rng(seed))  # unbiased
        dr = run_dead_reckoning(imu, ImuParams(init_source="rest"))
        assert not dr.accel_bias_mps2.any(), dr.bias_detail
        kept_g += bool(dr.gyro_bias_radps.any())
        d2_g.append(float(dr.bias_detail.split("gyro bias ")[1].split("d2 ")[1][:-1]))
        always = run_dead_reckoning(imu, ImuParams(init_source="rest", bias_test_prob=None))
        assert always.gyro_bias_radps.any() and always.accel_bias_mps2.any()
    # the gyro's d2 of an unbiased IMU is chi-square with 3 dof (mean 3, std of a mean of 100:
    # 0.24; measured 3.51, and 1 of 100 drives over the 0.999 quantile)
    assert 2.3 < np.mean(d2_g) < 3.8 and kept_g <= 2
    imu = _rest_then_drive(7.0, np.random.default_rng(3))
    imu = ImuSamples(imu.t_s, imu.accel_mps2 + [0.0, 0.0, 0.02], imu.gyro_radps + 2e-4)
    dr = run_dead_reckoning(imu, ImuParams(init_source="rest"))
    np.testing.assert_allclose(dr.gyro_bias_radps, 2e-4, atol=1.5e-4)
    assert dr.accel_bias_mps2[2] == pytest.approx(0.02, abs=0.005)
    i0, i1 = dr.rest
    # the std of a mean of (i1 - i0) samples of 3e-4 and 0.01 white noise
    assert dr.bias_sigma[1] == pytest.approx(3e-4 / np.sqrt(i1 - i0), rel=0.3)
    assert dr.bias_sigma[0] == pytest.approx(0.01 / np.sqrt(i1 - i0), rel=0.3)
    assert dr.bias().gyro_sigma_radps == dr.bias_sigma[1]
    with pytest.raises(ConfigError, match=r"imu\.bias_test_prob"):
        ImuParams(bias_test_prob=1.5)


def test_imu_bias_validates() -> None:
    with pytest.raises(FusionError, match=r"ImuBias\.gyro_radps"):
        ImuBias(np.zeros(3), np.zeros(2))
    with pytest.raises(FusionError, match=r"ImuBias\.accel_mps2"):
        ImuBias(np.array([0.0, np.nan, 0.0]), np.zeros(3))
    with pytest.raises(FusionError, match=r"ImuBias\.rest_s"):
        ImuBias(np.zeros(3), np.zeros(3), rest_s=-1.0)
