"""Loaders on the real KITTI excerpts and on (copies of) the tiny synthetic drive."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geometry import inv_T
from odofuse.data import loaders
from odofuse.data.loaders import (
    ODOMETRY_TO_RAW,
    load_kitti_odometry,
    load_kitti_raw,
    load_synthetic,
    synthetic_drive,
    synthetic_key,
)
from odofuse.data.loaders.synthetic_drive import gyro_density
from odofuse.data.sequence import Sequence
from odofuse.errors import DataFormatError, MissingDataError, OdofuseError
from odofuse.io import kitti
from odofuse.vision.image_io import write_gray_png
from tests.data.conftest import TINY, TINY_SEED


# ---------------------------------------------------------------------- real: odometry
@pytest.mark.kitti
def test_odometry_06(kitti_root: Path) -> None:
    seq = load_kitti_odometry(kitti_root / "odometry", "06")
    assert len(seq) == 51 and seq.name == "kitti_odometry/06"
    assert seq.calib.baseline_m == pytest.approx(0.537, abs=1e-3)
    assert seq.calib.image_size_px == (1226, 370)
    img = seq.frames.left(50)
    assert img.shape == (370, 1226) and img.dtype == np.uint8
    gt = seq.ground_truth
    assert (gt.world, gt.body) == ("cam0_first", "cam0")
    np.testing.assert_allclose(gt.T_world_body[0], np.eye(4), atol=1e-9)
    assert seq.t_s[0] == 0.0 and seq.t_s[-1] == pytest.approx(5.196, abs=1e-3)
    assert seq.imu is None and seq.gps is None and seq.calib.T_cam0_imu is None
    assert len(seq.fingerprint) == 64


@pytest.mark.kitti
def test_odometry_selection_rebases(kitti_root: Path) -> None:
    full = load_kitti_odometry(kitti_root / "odometry", "06")
    sub = load_kitti_odometry(kitti_root / "odometry", "06", first=10, last=40, step=10)
    assert len(sub) == 4
    np.testing.assert_allclose(sub.t_s, full.t_s[[10, 20, 30, 40]] - full.t_s[10])
    T = full.ground_truth.T_world_body
    np.testing.assert_allclose(sub.ground_truth.T_world_body[3], inv_T(T[10]) @ T[40],
                               atol=1e-9)
    assert sub.frames.left_paths[1].name == "000020.png"
    assert sub.fingerprint != full.fingerprint


@pytest.mark.kitti
def test_odometry_beyond_images(kitti_root: Path) -> None:
    with pytest.raises(MissingDataError, match="image_0"):
        load_kitti_odometry(kitti_root / "odometry", "06", last=51)


@pytest.mark.kitti
def test_odometry_06_with_raw(kitti_root: Path) -> None:
    seq = load_kitti_odometry(kitti_root / "odometry", "06", raw_root=kitti_root / "raw")
    rec = kitti.read_oxts(kitti_root / "raw/2011_09_30/2011_09_30_drive_0020_sync/oxts")
    assert len(seq.imu) == len(seq.gps) == 51
    np.testing.assert_array_equal(seq.imu.accel_mps2, rec[:51, 11:14])
    np.testing.assert_array_equal(seq.imu.gyro_radps, rec[:51, 17:20])
    np.testing.assert_array_equal(seq.gps.lla_deg_deg_m, rec[:51, 0:3])
    np.testing.assert_allclose(seq.gps.p_enu_m[0], 0.0, atol=1e-9)
    np.testing.assert_array_equal(seq.oxts.rpy_rad, rec[:51, 3:6])
    expected = kitti.read_raw_calib(kitti_root / "raw/2011_09_30").T_cam0_imu
    np.testing.assert_array_equal(seq.require_T_cam0_imu(), expected)
    # GPS (OXTS) path and odometry ground truth agree over the 5 s excerpt, up to the known
    # along-track offset of ~1.3 m over the first frames (raw/CALIB_PROVENANCE.txt, check 3)
    gps_len = np.linalg.norm(np.diff(seq.gps.p_enu_m, axis=0), axis=1).sum()
    assert gps_len == pytest.approx(seq.ground_truth.path_length_m(), rel=0.04)
    plain = load_kitti_odometry(kitti_root / "odometry", "06")
    assert seq.fingerprint != plain.fingerprint
    # KITTI's IMU is an OXTS RT3003; without the raw records there is no IMU to name
    assert seq.imu_grade == "oxts_rt3003" and plain.imu_grade is None
    assert seq.imu_rates == "interval_mean" and plain.imu_rates is None
    # records 0-11 of drive 0020 were filled in by the logger (modes -1), the rest are real
    np.testing.assert_array_equal(seq.oxts.filled, np.arange(51) < 12)
    np.testing.assert_array_equal(seq.oxts.filled, np.any(rec[:51, 27:30] < 0, axis=1))


@pytest.mark.kitti
def test_odometry_offset_record_index(kitti_root: Path) -> None:
    sub = load_kitti_odometry(kitti_root / "odometry", "06", first=5, last=9,
                              raw_root=kitti_root / "raw")
    rec = kitti.read_oxts(kitti_root / "raw/2011_09_30/2011_09_30_drive_0020_sync/oxts")
    np.testing.assert_array_equal(sub.imu.accel_mps2, rec[5:10, 11:14])


def _fake_odometry(root: Path, seq: str, n: int) -> None:
    d = root / "dataset" / "sequences" / seq
    for cam in ("image_0", "image_1"):
        (d / cam).mkdir(parents=True)
        for i in range(n):
            write_gray_png(d / cam / f"{i:06d}.png", np.full((8, 12), 10 * i, np.uint8))
    P0 = np.array([[100.0, 0, 6, 0], [0, 100, 4, 0], [0, 0, 1, 0]])
    P1 = P0.copy()
    P1[0, 3] = -50.0
    kitti.write_odometry_calib(d / "calib.txt", {"P0": P0, "P1": P1})
    kitti.write_times(d / "times.txt", np.arange(n + 2) * 0.1)


def test_sequence_03_has_no_raw(tmp_path: Path) -> None:
    _fake_odometry(tmp_path, "03", 3)
    seq = load_kitti_odometry(tmp_path, "03")
    assert len(seq) == 3 and seq.ground_truth is None and seq.calib.baseline_m == 0.5
    with pytest.raises(MissingDataError, match="03 has no KITTI raw drive"):
        load_kitti_odometry(tmp_path, "03", raw_root=tmp_path)


def test_odometry_left_right_count_mismatch(tmp_path: Path) -> None:
    _fake_odometry(tmp_path, "04", 3)
    (tmp_path / "dataset/sequences/04/image_1/000002.png").unlink()
    with pytest.raises(DataFormatError, match="3 images in .*image_0 but 2 in .*image_1"):
        load_kitti_odometry(tmp_path, "04")


def test_missing_sequence_folder(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="missing folder"):
        load_kitti_odometry(tmp_path, "06")


def test_mapping_table() -> None:
    assert "03" not in ODOMETRY_TO_RAW
    assert ODOMETRY_TO_RAW["08"].start == 1100 and ODOMETRY_TO_RAW["08"].end == 5170
    assert ODOMETRY_TO_RAW["00"].date == "2011_10_03" and ODOMETRY_TO_RAW["00"].drive == "0027"
    assert ODOMETRY_TO_RAW["06"] == loaders.RawDriveRange("2011_09_30", "0020", 0, 1100)


# --------------------------------------------------------------------------- real: raw
@pytest.mark.kitti
def test_raw_0020_path_length_matches_poses_06(kitti_root: Path) -> None:
    seq = load_kitti_raw(kitti_root / "raw", "2011_09_30", "0020", last=1100)
    assert seq.frames is None and len(seq) == 1101
    gt = seq.ground_truth
    assert (gt.world, gt.body) == ("level", "imu")
    np.testing.assert_allclose(gt.p_world_m[0], 0.0, atol=1e-9)
    T06 = kitti.read_poses(kitti_root / "odometry/dataset/poses/06.txt")
    len06 = np.linalg.norm(np.diff(T06[:, :3, 3], axis=0), axis=1).sum()
    assert gt.path_length_m() == pytest.approx(len06, rel=0.01)
    assert seq.calib is not None and seq.calib.T_cam0_imu is not None
    # synced 10 Hz; IMU, GPS and OXTS extras share the frame clock
    assert np.median(np.diff(seq.t_s)) == pytest.approx(0.1, abs=0.01)
    np.testing.assert_array_equal(seq.imu.t_s, seq.t_s)
    # at the start the car stands still and the accelerometer sees gravity
    assert np.linalg.norm(seq.imu.accel_mps2, axis=1).mean() == pytest.approx(9.81, abs=0.3)


@pytest.mark.kitti
@pytest.mark.parametrize("drive", ["0001", "0005", "0009", "0022", "0036", "0101"])
def test_raw_2011_09_26_drives(kitti_root: Path, drive: str) -> None:
    seq = load_kitti_raw(kitti_root / "raw", "2011_09_26", drive)
    drive_dir = kitti_root / f"raw/2011_09_26/2011_09_26_drive_{drive}_sync"
    n = len(list((drive_dir / "oxts/data").glob("*.txt")))
    assert len(seq) == n
    n_images = len(list((drive_dir / "image_00/data").glob("*.png")))
    if n_images:  # drive 0001 ships its first stereo frames with their OXTS records
        assert seq.frames is not None and seq.has_cameras
        assert len(seq.frames.left_paths) == len(seq.frames.right_paths) == n_images == n
    else:
        assert seq.frames is None
    assert seq.calib.image_size_px == (1242, 375)
    assert seq.imu_grade == "oxts_rt3003"
    # the synced records' rates are interval means; their noise is not the grade's
    assert (seq.imu_rates, seq.imu_gyro_noise_density_radps_per_sqrt_hz) == (
        "interval_mean", None)
    v = np.linalg.norm(seq.oxts.v_enu_mps, axis=1)
    dist = np.linalg.norm(np.diff(seq.gps.p_enu_m, axis=0), axis=1).sum()
    assert dist == pytest.approx(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(seq.t_s)), rel=0.05,
                                 abs=1.0)


def test_raw_missing_drive(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="missing folder"):
        load_kitti_raw(tmp_path, "2011_09_30", "0020")


# ---------------------------------------------------------------- synthetic through raw
def _drive(cache: Path) -> Path:
    return cache / "synthetic" / synthetic_key(TINY, TINY_SEED)


def _copy(tiny_cache: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "drive"
    shutil.copytree(_drive(tiny_cache), dst)
    return dst


def test_synthetic_loads_as_raw(tiny_seq: Sequence, tiny_cache: Path) -> None:
    assert len(tiny_seq) == TINY.route.n_frames and tiny_seq.has_cameras
    assert tiny_seq.ground_truth.world == "cam0_first"
    assert tiny_seq.calib.baseline_m == pytest.approx(TINY.camera.baseline_m)
    again = load_kitti_raw(_drive(tiny_cache), TINY.geo.date, TINY.geo.drive)
    assert again.fingerprint == tiny_seq.fingerprint
    # a "custom" IMU has no grade; read as KITTI raw data, the drive is taken for KITTI's
    assert tiny_seq.imu_grade is None and again.imu_grade == "oxts_rt3003"
    np.testing.assert_allclose(tiny_seq.t_s, np.arange(TINY.route.n_frames) / TINY.route.rate_hz,
                               atol=1e-9)


def test_filled_oxts_records_are_flagged(tiny_cache: Path, tmp_path: Path) -> None:
    root = _copy(tiny_cache, tmp_path)
    assert not load_kitti_raw(root, TINY.geo.date, TINY.geo.drive).oxts.filled.any()
    f = root / TINY.geo.date / f"{TINY.geo.date}_drive_{TINY.geo.drive}_sync" / "oxts" / "data" / (
        f"{3:010d}.txt")
    values = f.read_text().split()
    values[27:30] = ["-1"] * 3  # posmode, velmode, orimode of a record the logger filled in
    f.write_text(" ".join(values) + "\n")
    seq = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    np.testing.assert_array_equal(np.flatnonzero(seq.oxts.filled), [3])
    np.testing.assert_array_equal(seq.oxts.filled_mask(), seq.oxts.filled)


def test_frame_count_mismatch(tiny_cache: Path, tmp_path: Path) -> None:
    root = _copy(tiny_cache, tmp_path)
    drive = root / TINY.geo.date / f"{TINY.geo.date}_drive_{TINY.geo.drive}_sync"
    for cam in ("image_00", "image_01"):
        (drive / cam / "data" / f"{TINY.route.n_frames - 1:010d}.png").unlink()
    with pytest.raises(DataFormatError, match="frame-count mismatch") as info:
        load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    assert str(drive / "image_00" / "data") in str(info.value)
    assert str(drive / "oxts" / "data") in str(info.value)


def test_unreadable_png_in_drive(tiny_cache: Path, tmp_path: Path) -> None:
    root = _copy(tiny_cache, tmp_path)
    png = (root / TINY.geo.date / f"{TINY.geo.date}_drive_{TINY.geo.drive}_sync"
           / "image_01/data/0000000003.png")
    png.write_bytes(b"not a png")
    seq = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    seq.frames.right(2)
    with pytest.raises(DataFormatError, match="unreadable image") as info:
        seq.frames.right(3)
    assert str(png) in str(info.value)


def test_fingerprint_follows_content(tiny_cache: Path, tmp_path: Path) -> None:
    root = _copy(tiny_cache, tmp_path)
    a = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    f = (root / TINY.geo.date / f"{TINY.geo.date}_drive_{TINY.geo.drive}_sync"
         / "oxts/data/0000000005.txt")
    vals = f.read_text().split()
    vals[12] = "0.5"
    f.write_text(" ".join(vals) + "\n")
    b = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    assert a.fingerprint != b.fingerprint
    c = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive, last=TINY.route.n_frames - 2)
    assert c.fingerprint != b.fingerprint


def test_load_synthetic_failure_leaves_nothing(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(out_dir: Path, params, rng, n_jobs: int = 1, progress=None) -> None:
        (Path(out_dir) / "half").mkdir()
        raise RuntimeError("disk full")

    monkeypatch.setattr(synthetic_drive, "generate_drive", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        load_synthetic(tmp_path, TINY, 1)
    # only the drive's (empty) lock file, never a half-written drive
    assert [p.name for p in (tmp_path / "synthetic").iterdir()] == [
        f".lock-{synthetic_key(TINY, 1)}"]


def test_load_synthetic_race(tiny_cache: Path, tmp_path: Path,
                             monkeypatch: pytest.MonkeyPatch) -> None:
    """Another process finishes first: ours is discarded and theirs is read."""
    target = tmp_path / "synthetic" / synthetic_key(TINY, TINY_SEED)

    def other_process_wins(out_dir: Path, params, rng, n_jobs: int = 1, progress=None) -> None:
        shutil.copytree(_drive(tiny_cache), target)
        (Path(out_dir) / "ours").mkdir()

    monkeypatch.setattr(synthetic_drive, "generate_drive", other_process_wins)
    seq = load_synthetic(tmp_path, TINY, TINY_SEED)
    assert sorted(p.name for p in (tmp_path / "synthetic").iterdir()) == [
        f".lock-{target.name}", target.name]
    assert not (target / "ours").exists() and len(seq) == TINY.route.n_frames


def test_bad_selection(tiny_cache: Path) -> None:
    from odofuse.errors import ConfigError

    root = _drive(tiny_cache)
    with pytest.raises(ConfigError, match="bad frame selection"):
        load_kitti_raw(root, TINY.geo.date, TINY.geo.drive, first=5, last=2)
    with pytest.raises(ConfigError, match="bad frame selection"):
        load_kitti_raw(root, TINY.geo.date, TINY.geo.drive, step=0)
    with pytest.raises(MissingDataError, match="frames 0..19"):
        load_kitti_raw(root, TINY.geo.date, TINY.geo.drive, first=20)


def test_step_gives_each_frame_the_imu_of_its_whole_interval(tiny_cache: Path,
                                                             tmp_path: Path) -> None:
    """dataset.step drops camera frames, not the IMU's measurements between them: a frame's
    rate is the mean of the OXTS records since the previous frame (interval means, as the
    synced rates are), its acceleration the mean of the records around it (instantaneous
    samples); its fix is its own record's."""
    root = _drive(tiny_cache)
    full = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    sub = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive, first=1, last=13, step=3)
    idx = np.arange(1, 14, 3)
    np.testing.assert_allclose(sub.t_s, full.t_s[idx] - full.t_s[1], atol=1e-12)
    for k in range(1, len(idx)):
        span = slice(idx[k - 1] + 1, idx[k] + 1)
        np.testing.assert_allclose(sub.imu.gyro_radps[k], full.imu.gyro_radps[span].mean(0))
    for k in range(1, len(idx) - 1):
        around = slice(idx[k] - 1, idx[k] + 2)  # [idx - 1.5, idx + 1.5] in records
        np.testing.assert_allclose(sub.imu.accel_mps2[k], full.imu.accel_mps2[around].mean(0))
    for k in (0, -1):  # the ends have no interval before (rates) or around (accelerations)
        np.testing.assert_array_equal(sub.imu.accel_mps2[k], full.imu.accel_mps2[idx[k]])
    np.testing.assert_array_equal(sub.imu.gyro_radps[0], full.imu.gyro_radps[1])
    np.testing.assert_array_equal(sub.gps.lla_deg_deg_m, full.gps.lla_deg_deg_m[idx])
    np.testing.assert_array_equal(sub.oxts.rpy_rad, full.oxts.rpy_rad[idx])
    assert (sub.imu.records_per_sample, full.imu.records_per_sample) == (3, 1)
    # the records between the frames are read, so they are part of the content
    copy = _copy(tiny_cache, tmp_path)
    f = copy / TINY.geo.date / f"{TINY.geo.date}_drive_{TINY.geo.drive}_sync" / "oxts" / (
        "data") / f"{2:010d}.txt"
    values = f.read_text().split()
    values[19] = repr(float(values[19]) + 0.03)  # wz of a record between frames 0 and 1
    f.write_text(" ".join(values) + "\n")
    edited = load_kitti_raw(copy, TINY.geo.date, TINY.geo.drive, first=1, last=13, step=3)
    assert edited.fingerprint != sub.fingerprint
    assert edited.imu.gyro_radps[1, 2] == pytest.approx(sub.imu.gyro_radps[1, 2] + 0.01)


@pytest.mark.kitti
def test_odometry_step_averages_the_real_raw_records_between_frames(kitti_root: Path) -> None:
    # records 0-11 of drive 0020 were filled in by the logger; they enter no mean
    sub = load_kitti_odometry(kitti_root / "odometry", "06", last=20, step=5,
                              raw_root=kitti_root / "raw")
    rec = kitti.read_oxts(kitti_root / "raw/2011_09_30/2011_09_30_drive_0020_sync/oxts")
    np.testing.assert_array_equal(sub.imu.gyro_radps[:2], rec[[0, 5], 17:20])
    np.testing.assert_array_equal(sub.imu.gyro_radps[2], rec[10, 17:20])  # 6-10: all filled
    np.testing.assert_allclose(sub.imu.gyro_radps[3], rec[12:16, 17:20].mean(0))
    # accelerations: the records around the frame, halfway to its neighbours (12.5..17.5)
    np.testing.assert_allclose(sub.imu.accel_mps2[3], rec[13:18, 11:14].mean(0))
    np.testing.assert_array_equal(sub.imu.accel_mps2[4], rec[20, 11:14])  # the last frame
    np.testing.assert_array_equal(sub.gps.lla_deg_deg_m, rec[[0, 5, 10, 15, 20], 0:3])


def test_truth_is_at_the_camera_timestamps(tiny_cache: Path, tmp_path: Path) -> None:
    # KITTI's synced OXTS record is the nearest 100 Hz one, up to 5 ms off the image: the
    # truth of an image is the OXTS motion interpolated to the image's own timestamp
    root = _copy(tiny_cache, tmp_path)
    drive = root / TINY.geo.date / f"{TINY.geo.date}_drive_{TINY.geo.drive}_sync"
    before = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    stamps = drive / "image_00" / "timestamps.txt"
    t_ns = kitti.read_raw_timestamps_ns(stamps)
    shift_s = 0.003
    t_ns[4] += int(shift_s * 1e9)
    kitti.write_raw_timestamps(stamps, t_ns)
    after = load_kitti_raw(root, TINY.geo.date, TINY.geo.drive)
    assert after.t_s[4] == pytest.approx(before.t_s[4] + shift_s, abs=1e-9)
    p0, p1 = before.ground_truth.T_world_body[:, :3, 3], after.ground_truth.T_world_body[:, :3, 3]
    f = shift_s / (before.t_s[5] - before.t_s[4])
    # linear in the IMU's position; cam0 also swings on its lever arm (tens of microns)
    np.testing.assert_allclose(p1[4], p0[4] + f * (p0[5] - p0[4]), atol=5e-5)
    others = np.arange(len(p0)) != 4
    np.testing.assert_allclose(after.ground_truth.T_world_body[others],
                               before.ground_truth.T_world_body[others], atol=1e-9)
    assert np.linalg.norm(p1[4] - p0[4]) > 1e-3  # the tiny drive moves: the shift shows


def test_a_synthetic_drive_names_its_imu_grade(tmp_path: Path) -> None:
    """The drive's IMU class is its ``Sequence.imu_grade``; a name outside the grades fails."""
    few = TINY.with_parts(route={"n_frames": 4}, imu={"grade": "tactical_mems"})
    seq = load_synthetic(tmp_path, few, TINY_SEED)
    assert seq.imu_grade == "tactical_mems"
    with pytest.raises(OdofuseError, match="imu_grade 'mems'"):
        dataclasses.replace(seq, imu_grade="mems")


def test_a_synthetic_drive_states_how_its_gyro_records_were_made(tmp_path: Path) -> None:
    """``Sequence.imu_rates`` is ``dataset.synthetic.imu.rates``; the records' noise density
    is the grade's angle random walk (ADIS16488A: 0.26 deg/sqrt(h)) or a custom IMU's
    per-sample std times sqrt(1 / rate); a custom IMU without noise states none. A rate
    kind or density out of range names its field."""
    few = TINY.with_parts(route={"n_frames": 4}, imu={"grade": "tactical_mems"})
    seq = load_synthetic(tmp_path, few, TINY_SEED)
    assert seq.imu_rates == "instantaneous"
    assert seq.imu_gyro_noise_density_radps_per_sqrt_hz == pytest.approx(
        np.radians(0.26) / 60.0)
    custom = TINY.with_parts(route={"n_frames": 4, "rate_hz": 20.0},
                             imu={"gyro_noise_std_radps": 0.002, "rates": "interval_mean"})
    assert gyro_density(custom) == pytest.approx(0.002 * np.sqrt(1 / 20.0))
    assert gyro_density(TINY.with_parts(imu={"gyro_noise_std_radps": 0.0})) is None
    with pytest.raises(OdofuseError, match="imu_rates 'sampled'"):
        dataclasses.replace(seq, imu_rates="sampled")
    for bad in (0.0, -1e-4, float("nan"), "1e-4"):
        with pytest.raises(OdofuseError, match="imu_gyro_noise_density_radps_per_sqrt_hz"):
            dataclasses.replace(seq, imu_gyro_noise_density_radps_per_sqrt_hz=bad)
