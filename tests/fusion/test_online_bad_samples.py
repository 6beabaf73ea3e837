"""OnlineFusion against bad streams: NaNs, repeated and reversed times, absurd values, IMU gaps."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.errors import FusionError
from odofuse.online import MAX_IMU_GAP_S, OnlineFusion
from tests.fusion import synth

GPS_SIGMA_M = 1.5


def _stream(n: int = 200, seed: int = 0) -> list[tuple]:
    """Clean IMU+GPS samples of the synthetic circle drive: ``[(kind, t, *values)]`` in the
    order they arrive (the fix before the IMU sample of its epoch)."""
    drive = synth.circle_drive(n=n)
    rng = np.random.default_rng(seed)
    out: list[tuple] = []
    for k, t in enumerate(drive.imu.t_s):
        out.append(("gps", t, drive.truth.p_world_m[k] + rng.normal(0.0, GPS_SIGMA_M, 3)))
        out.append(("imu", t, drive.imu.accel_mps2[k].copy(), drive.imu.gyro_radps[k].copy()))
    return out


def _online(**kw) -> OnlineFusion:
    drive = synth.circle_drive(n=2)
    return OnlineFusion(synth.true_init(drive), synth.sigmas(gps_m=GPS_SIGMA_M), **kw)


def _feed(online: OnlineFusion, stream: list[tuple]) -> list:
    """Feed ``stream``; the poses returned by ``add_imu`` (None where it returned none)."""
    poses = []
    for kind, t, *vals in stream:
        if kind == "gps":
            online.add_gps(t, *vals)
        else:
            poses.append(online.add_imu(t, *vals))
    return poses


def _track(poses: list) -> np.ndarray:
    return np.array([p.T_level_imu for p in poses if p is not None])


def _bad_stream() -> tuple[list[tuple], list[int], dict[str, int]]:
    """The clean stream with bad samples put in: (stream, indices of the bad entries, the
    counts OnlineFusion(on_bad_sample="skip") must report)."""
    stream: list[tuple] = []
    idx: list[int] = []
    for i, (kind, t, *vals) in enumerate(_stream()):
        k, bad = i // 2, None
        if kind == "gps" and k == 130:  # a NaN fix just before the good one
            idx.append(len(stream))
            stream.append(("gps", t, np.array([np.nan, 1.0, 2.0])))
        stream.append((kind, t, *vals))
        if kind == "imu" and k == 30:
            bad = ("imu", t + 0.05, np.array([np.nan, 0.0, 9.81]), vals[1])
        elif kind == "imu" and k == 50:
            bad = ("imu", t, *vals)  # a repeat
        elif kind == "imu" and k == 70:
            bad = ("imu", t - 0.35, *vals)  # a reversal
        elif kind == "imu" and k == 90:
            bad = ("imu", np.nan, *vals)
        elif kind == "imu" and k == 110:
            bad = ("imu", t + 0.05, vals[0], np.array([0.0, np.inf, 0.0]))
        elif kind == "gps" and k == 150:
            bad = ("gps", t - 1.0, vals[0])  # a fix older than the last one
        if bad is not None:
            idx.append(len(stream))
            stream.append(bad)
    counts = {"imu.nonfinite": 3, "imu.out_of_order": 2, "gps.nonfinite": 1,
              "gps.out_of_order": 1}
    return stream, idx, counts


def test_skip_drops_bad_samples_and_counts_them() -> None:
    """With ``on_bad_sample="skip"`` a stream with NaNs, repeats and reversals gives every
    pose finite and exactly the track of the same stream without the bad samples."""
    stream, idx, counts = _bad_stream()
    online = _online(on_bad_sample="skip")
    poses = _feed(online, stream)
    assert dict(online.skipped) == counts
    good = [s for i, s in enumerate(stream) if i not in idx]
    ref = _online()
    track, ref_track = _track(poses), _track(_feed(ref, good))
    assert len(track) == 200 and np.all(np.isfinite(track))
    np.testing.assert_array_equal(track, ref_track)
    assert sum(p is None for p in poses) == 5  # the five bad IMU samples return no pose
    assert not any(p.imu_gap for p in poses if p is not None)
    drive = synth.circle_drive(n=200)
    err = np.linalg.norm(track[:, :3, 3] - drive.truth.p_world_m, axis=1)
    assert err[-50:].max() < 1.5


@pytest.mark.parametrize("bad", [0, 1, 2, 3, 4, 5, 6])
def test_error_names_the_bad_sample_and_leaves_the_filter_as_it_was(bad) -> None:
    """With ``on_bad_sample="error"`` (the default) each bad sample raises a FusionError
    that names it; the caller can go on, and the track equals the clean stream's."""
    stream, idx, _ = _bad_stream()
    expect = ["accel_mps2 = \\[ *nan", "a repeat", "a reversal", "time t_s = nan",
              "gyro_radps = \\[.*inf", "p_level_m = \\[nan", "a reversal"][bad]
    online = _online()
    poses = []
    for i, (kind, t, *vals) in enumerate(stream):
        add = online.add_gps if kind == "gps" else online.add_imu
        if i == idx[bad]:
            with pytest.raises(FusionError, match=f"OnlineFusion.add_{kind}: bad {kind} "
                                                  f"sample: .*{expect}"):
                add(t, *vals)
            continue
        if i in idx:
            continue
        pose = add(t, *vals)
        if kind == "imu":
            poses.append(pose)
    assert not online.skipped
    ref = _track(_feed(_online(), [s for i, s in enumerate(stream) if i not in idx]))
    np.testing.assert_array_equal(_track(poses), ref)


def test_one_nan_imu_sample_does_not_poison_the_track() -> None:
    """One NaN in an IMU sample, then good samples and fixes: every later pose is finite
    and as accurate as without the NaN (the failure mode: NaN from there on)."""
    stream = _stream(n=60)
    k = 2 * 30 + 1  # the IMU sample of epoch 30
    kind, t, f, w = stream[k]
    stream[k] = (kind, t, np.array([f[0], np.nan, f[2]]), w)
    online = _online(on_bad_sample="skip")
    poses = _feed(online, stream)
    assert poses[30] is None and online.skipped == {"imu.nonfinite": 1}
    after = _track(poses[31:])
    assert len(after) == 29 and np.all(np.isfinite(after))
    drive = synth.circle_drive(n=60)
    err = np.linalg.norm(after[:, :3, 3] - drive.truth.p_world_m[31:], axis=1)
    assert err.max() < 2.0


@pytest.mark.parametrize("absurd", ["imu", "gps"])
def test_an_epoch_that_would_turn_the_state_nonfinite_is_undone(absurd) -> None:
    """A finite but absurd sample (1e200 m/s^2, a fix 1e200 m off) would overflow the
    covariance or the GPS log-likelihood: the epoch is undone (an absurd fix: run again
    without it), so the track equals the stream's without that sample. It comes amid GPS
    jumps that the gate, its recovery and the bias fault test see, whose state is restored
    too."""
    stream = _stream()
    for i in range(2 * 60, 2 * 90, 2):  # 10 m GPS jumps: rejected, then gate recovery
        kind, t, p = stream[i]
        stream[i] = (kind, t, p + 10.0)
    k = 2 * 80 + (1 if absurd == "imu" else 0)
    kind, t, *vals = stream[k]
    stream[k] = ((kind, t, np.array([1e200, 0.0, 9.81]), vals[1]) if absurd == "imu"
                 else (kind, t, vals[0] + [1e200, 0.0, 0.0]))
    online = _online(on_bad_sample="skip")
    poses = _feed(online, stream)
    assert online.skipped == {"epoch.nonfinite_state": 1}
    f = online.filter
    assert f.n_rejected > 0 and f.n_recover > 0 and f.n_bias_reopened > 0
    assert (poses[80] is None) is (absurd == "imu")
    ref = _feed(_online(), stream[:k] + stream[k + 1:])
    np.testing.assert_array_equal(_track(poses), _track(ref))
    assert np.isfinite(f.gps_loglik) and np.all(np.isfinite(f.kf.P))
    with pytest.raises(FusionError, match="would turn the filter state non-finite"):
        _feed(_online(), stream)


def _gap_stream(gap_s: float, n_before: int = 100, n_after: int = 200, gps_at_gap: bool = True
                ) -> tuple[list[tuple], np.ndarray]:
    """The circle drive with its samples from ``n_before`` on delayed by ``gap_s`` (the
    drive goes on meanwhile); returns (stream, true positions of the IMU epochs)."""
    k_gap = int(round(gap_s / 0.1))
    drive = synth.circle_drive(n=n_before + k_gap + n_after)
    rng = np.random.default_rng(0)
    keep = list(range(n_before)) + list(range(n_before + k_gap, n_before + k_gap + n_after))
    stream = []
    for k in keep:
        t = drive.imu.t_s[k]
        if gps_at_gap or k != n_before + k_gap:
            stream.append(("gps", t, drive.truth.p_world_m[k] + rng.normal(0, GPS_SIGMA_M, 3)))
        stream.append(("imu", t, drive.imu.accel_mps2[k], drive.imu.gyro_radps[k]))
    return stream, drive.truth.p_world_m[keep]


def test_a_one_hour_imu_gap_is_flagged_with_a_grown_covariance() -> None:
    """An hour without IMU samples (and no fix at its end) is bridged by the
    constant-velocity model: the pose is flagged, its covariance covers its error, and the
    track is finite and back near the fixes' accuracy 15-30 s after; one IMU step across it
    (no limit) is off by thousands of km with a covariance that claims a fraction of it."""
    stream, p_true = _gap_stream(3600.0, n_after=300, gps_at_gap=False)
    online = _online()
    poses = _feed(online, stream)
    gap = poses[100]
    assert gap.imu_gap and gap.imu_gap_s == pytest.approx(3600.1)
    assert online.n_imu_gaps == 1 and not any(p.imu_gap for p in poses[:100] + poses[101:])
    err = np.linalg.norm(gap.T_level_imu[:3, 3] - p_true[100])
    std = np.sqrt(np.trace(gap.cov_pos_m2))
    assert gap.spread_m == pytest.approx(std)
    assert err < 3.0 * std
    assert std > 1e3 * np.sqrt(np.trace(poses[99].cov_pos_m2))
    track = _track(poses)
    assert np.all(np.isfinite(track))
    err_after = np.linalg.norm(track[250:, :3, 3] - p_true[250:], axis=1)
    assert err_after.max() < 2.9  # measured 2.32 m
    poses_inf = _feed(_online(max_imu_gap_s=float("inf")), stream)
    err_inf = np.linalg.norm(poses_inf[100].T_level_imu[:3, 3] - p_true[100])
    assert not poses_inf[100].imu_gap
    assert err_inf > 1e6 and err_inf > 3.0 * poses_inf[100].spread_m


def test_gaps_below_the_limit_are_integrated_and_longer_ones_bridged() -> None:
    """An interval below the limit is one IMU step (the same track as with no limit, not
    flagged); past it, the pose is flagged and the track differs from the one-step one."""
    for interval_s, flagged in ((MAX_IMU_GAP_S - 0.1, False), (MAX_IMU_GAP_S + 0.1, True)):
        stream, _ = _gap_stream(interval_s - 0.1, n_after=50)
        a = _feed(_online(), stream)
        b = _feed(_online(max_imu_gap_s=float("inf")), stream)
        assert a[100].imu_gap is flagged
        assert a[100].imu_gap_s == (pytest.approx(interval_s) if flagged else 0.0)
        same = np.array_equal(_track(a), _track(b))
        assert same is not flagged


def test_vision_frames_out_of_order_or_without_imu() -> None:
    """With vision: a frame whose time runs back is skipped and counted, a non-finite VO
    pose leaves an epoch without VO, and a frame without an IMU sample is flagged."""
    drive = synth.circle_drive(n=40)
    inputs = synth.inputs(drive, np.random.default_rng(2))
    from odofuse.core.types import StereoCalib

    calib = StereoCalib(np.diag([700.0, 700.0, 1.0]), 0.54, (100, 100), inputs.T_cam0_imu)

    def run(bad: bool) -> tuple[OnlineFusion, list]:
        online = OnlineFusion(inputs.init, inputs.sigmas, sensors={"vision", "imu"},
                              calib=calib, on_bad_sample="skip")
        out = []
        for k, t in enumerate(inputs.t_s):
            if k != 25:  # no IMU sample for frame 25
                online.add_imu(t, inputs.imu.accel_mps2[k], inputs.imu.gyro_radps[k])
            T = None if k == 0 else inputs.vo_T_prev_curr[k - 1]
            if k == 10:
                T = np.full((4, 4), np.nan) if bad else None
            out.append(online.add_vo(t, T))
            if bad and k == 20:
                assert online.add_vo(t - 0.05, T) is None
        return online, out

    online, poses = run(True)
    assert dict(online.skipped) == {"vo.nonfinite": 1, "frame.out_of_order": 1}
    ref_online, ref = run(False)
    np.testing.assert_array_equal(_track(poses), _track(ref))
    assert [k for k, p in enumerate(poses) if p.imu_gap] == [25, 26]
    assert poses[25].imu_gap_s == pytest.approx(0.1)
    with pytest.raises(FusionError, match="bad vo sample: T_prev_curr_cam0 = "):
        OnlineFusion(inputs.init, inputs.sigmas, sensors={"vision", "imu"},
                     calib=calib).add_vo(0.0, np.full((4, 4), np.nan))


def test_constructor_checks_its_settings() -> None:
    with pytest.raises(FusionError, match="on_bad_sample must be one of"):
        _online(on_bad_sample="ignore")
    with pytest.raises(FusionError, match="max_imu_gap_s must be > 0"):
        _online(max_imu_gap_s=0.0)
