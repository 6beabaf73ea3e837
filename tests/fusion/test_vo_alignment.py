"""Visual-inertial alignment (odofuse.fusion.vo_alignment): roll, pitch and velocity from VO."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from odofuse.core.geometry import make_T, relative_T, rot_z, so3_exp, so3_log
from odofuse.core.imu import InitialState
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion.joint import JointParams, run_joint
from odofuse.fusion.joint.settings import VoUpdate
from odofuse.fusion.vo_alignment import align_with_vo
from tests.fusion import synth

G = 9.81


def _drive(rng: np.random.Generator, n: int = 60, sub: int = 20, dt_s: float = 0.1):
    """An accelerating, turning, slightly tilted car: frame times, true attitudes (n, 3, 3),
    positions (n, 3), exact specific force and angular rate at the frames and the initial
    velocity, from a fine integration (``sub`` steps a frame)."""
    h = dt_s / sub
    t = np.arange((n - 1) * sub + 1) * h
    yaw0, yaw_rate = rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1)
    s0, accel = rng.uniform(3.0, 15.0), rng.uniform(-1.0, 1.5)
    yaw, s = yaw0 + yaw_rate * t, s0 + accel * t
    tilt = so3_exp(np.r_[rng.uniform(-0.03, 0.03, 2), 0.0])
    R = tilt[None] @ rot_z(yaw)
    v = np.stack([s * np.cos(yaw), s * np.sin(yaw), np.zeros_like(s)], axis=1)
    a = np.stack([accel * np.cos(yaw) - s * yaw_rate * np.sin(yaw),
                  accel * np.sin(yaw) + s * yaw_rate * np.cos(yaw), np.zeros_like(s)], axis=1)
    p = np.concatenate([np.zeros((1, 3)), np.cumsum(0.5 * (v[1:] + v[:-1]) * h, axis=0)])
    f = np.einsum("nji,nj->ni", R, a - np.array([0.0, 0.0, -G]))
    k = np.arange(0, len(t), sub)
    w = np.tile([0.0, 0.0, yaw_rate], (n, 1))  # R = tilt Rz(yaw): the body turns about z
    return t[k], R[k], p[k], f[k], w, v[0]


def _vo(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    return relative_T(make_T(R, p))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_alignment_recovers_roll_pitch_and_velocity(seed: int) -> None:
    rng = np.random.default_rng(seed)
    t, R, p, f, w, v0 = _drive(rng)
    err = so3_exp(rng.uniform(-0.04, 0.04, 3))  # a levelling error of up to 2.3 deg an axis
    guess = InitialState(np.ones(3), np.zeros(3), err @ R[0], "gps", yaw_sigma_rad=0.01)
    out = align_with_vo(guess, t, f, w, _vo(R, p), None, 5.0, G)
    left = so3_log(out.init.R_level_imu @ R[0].T)
    # measured: roll/pitch left below 2e-6 rad; the heading error is the guess's
    assert np.abs(left[:2]).max() < 1e-5
    assert abs(left[2] - so3_log(err)[2]) < 0.003
    # the velocity is in the guess's heading
    v_expected = rot_z(left[2]) @ v0
    assert np.linalg.norm(out.init.v_level_mps - v_expected) < 0.01
    assert out.frames == 51 and out.window_s == pytest.approx(5.0)
    assert np.array_equal(out.init.p_level_m, guess.p_level_m)
    assert out.init.yaw_sigma_rad == guess.yaw_sigma_rad


def test_alignment_with_noisy_vo_beats_a_degree_of_levelling_error() -> None:
    """VO steps 2 cm and 0.1 mrad off (white, so VO's position walks), a levelling error of
    1.15 deg an axis: measured RMS over 10 drives 0.158 deg left, at most 0.262."""
    left = []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        t, R, p, f, w, _ = _drive(rng)
        T = _vo(R, p)
        T = T @ make_T(so3_exp(rng.standard_normal((len(T), 3)) * 1e-4),
                       rng.standard_normal((len(T), 3)) * 0.02)
        err = so3_exp(np.array([0.02, -0.02, 0.0]))
        guess = InitialState(np.zeros(3), np.zeros(3), err @ R[0], "gps")
        out = align_with_vo(guess, t, f, w, T, None, 5.0, G)
        left.append(np.degrees(np.abs(so3_log(out.init.R_level_imu @ R[0].T)[:2])).max())
    assert np.sqrt(np.mean(np.square(left))) < 0.2 and max(left) < 0.33


def test_an_accelerometer_bias_is_a_tilt() -> None:
    """An accelerometer bias the caller does not remove is a tilt of about |b| / g (the
    confound of every levelling); ``run_joint`` removes the rest biases it was given."""
    rng = np.random.default_rng(3)
    t, R, p, f, w, _ = _drive(rng)
    guess = InitialState(np.zeros(3), np.zeros(3), R[0], "gps")
    bias = np.array([0.05, 0.0, 0.0])  # 0.05 m/s^2 along the IMU's x axis: 0.292 deg
    out = align_with_vo(guess, t, f + bias, w, _vo(R, p), None, 5.0, G)
    left = np.degrees(np.linalg.norm(so3_log(out.init.R_level_imu @ R[0].T)[:2]))
    assert left == pytest.approx(np.degrees(0.05 / G), rel=0.1)


def test_too_few_frames_keep_the_guess() -> None:
    rng = np.random.default_rng(4)
    t, R, p, f, w, _ = _drive(rng)
    guess = InitialState(np.zeros(3), np.zeros(3), so3_exp(np.array([0.02, 0, 0])) @ R[0], "gps")
    T = _vo(R, p)
    failed = np.zeros(len(T), bool)
    for out in (align_with_vo(guess, t, f, w, T, None, 0.0, G),           # off
                align_with_vo(guess, t, f, w, T, None, 0.5, G),           # 6 frames
                align_with_vo(guess, t, f, w, T, np.r_[[False] * 4, [True], failed[5:]], 5.0,
                              G),
                align_with_vo(guess, t, f, np.where(np.arange(len(f))[:, None] == 3, np.nan, w),
                              T, None, 5.0, G)):                       # a NaN rate
        assert out.frames == 0 and out.init is guess
    later = align_with_vo(guess, t, f, w, T, np.r_[failed[:20], [True], failed[21:]], 5.0, G)
    assert later.frames == 21  # the frames before the first failed step


def test_run_joint_starts_vision_imu_from_the_alignment() -> None:
    """On the circle, a levelling error of 1 deg in roll is written into the first causal
    poses unless VO aligns it (measured: 1.000 deg without, 3e-4 deg with)."""
    drive = synth.circle_drive(n=120)
    rng = np.random.default_rng(0)
    R0 = so3_exp(np.radians([1.0, 0.0, 0.0])) @ drive.truth.T_world_body[0, :3, :3]
    init = InitialState(drive.truth.p_world_m[0], drive.v_level_mps[0], R0, "gps")
    inputs = replace(synth.inputs(drive, rng, vo_sigma_m=0.0, vo_sigma_rad=0.0), init=init)

    def roll0_deg(window_s: float) -> tuple[float, object]:
        params = JointParams(vo=VoUpdate(align_window_s=window_s))
        res = run_joint(inputs, params, frozenset({"imu", "vision"}))
        T0 = res.info["T_level_imu_filtered"][0]
        d = so3_log(T0[:3, :3] @ drive.truth.T_world_body[0, :3, :3].T)
        return float(np.degrees(abs(d[0]))), res.info.get("vo_alignment")

    off, none = roll0_deg(0.0)
    on, info = roll0_deg(3.0)
    assert none is None and off == pytest.approx(1.0, abs=0.01)
    assert on < 0.01 and info["frames"] == 31
    assert np.degrees(info["tilt_rad"][0]) == pytest.approx(-1.0, abs=0.01)


def test_alignment_window_is_checked() -> None:
    with pytest.raises(ConfigError, match="align_window_s"):
        VoUpdate(align_window_s=-1.0)



def test_the_aligned_state_states_its_roll_pitch_std() -> None:
    """The aligned state carries ``vo.align_rollpitch_sigma_rad``, which the filter's
    initial roll/pitch std then is (in place of ``prior.rollpitch_sigma_rad``)."""
    from odofuse.fusion.joint.prior import initial_sigmas

    rng = np.random.default_rng(5)
    t, R, p, f, w, _ = _drive(rng)
    guess = InitialState(np.zeros(3), np.zeros(3), R[0], "gps", yaw_sigma_rad=0.02)
    out = align_with_vo(guess, t, f, w, _vo(R, p), None, 5.0, G, rollpitch_sigma_rad=0.004)
    assert out.init.rollpitch_sigma_rad == 0.004 and guess.rollpitch_sigma_rad is None
    params = JointParams()
    assert np.array_equal(initial_sigmas(out.init, params, None, True)[6:8], [0.004, 0.004])
    assert np.array_equal(initial_sigmas(guess, params, None, True)[6:8],
                          2 * [params.prior.rollpitch_sigma_rad])
    with pytest.raises(FusionError, match="rollpitch_sigma_rad"):
        InitialState(np.zeros(3), np.zeros(3), R[0], "gps", rollpitch_sigma_rad=0.0)
    with pytest.raises(ConfigError, match="align_rollpitch_sigma_rad"):
        VoUpdate(align_rollpitch_sigma_rad=0.0)
