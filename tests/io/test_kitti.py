"""KITTI readers and writers: round trips, the real excerpts, one test per malformed case."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geometry import make_T, nearest_rotation, rot_from_rpy
from odofuse.errors import DataFormatError
from odofuse.io import kitti
from odofuse.vision.image_io import png_size_px, read_gray, write_gray_png

SEQ06 = Path("odometry/dataset/sequences/06")
DRIVE0020 = Path("raw/2011_09_30/2011_09_30_drive_0020_sync")


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _rand_T(rng: np.random.Generator, n: int) -> np.ndarray:
    rpy = rng.uniform(-np.pi, np.pi, (n, 3))
    return make_T(rot_from_rpy(rpy[:, 0], rpy[:, 1], rpy[:, 2]), rng.normal(0, 100, (n, 3)))


# --------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("labels", [True, False])
def test_odometry_calib_round_trip(tmp_path: Path, labels: bool) -> None:
    rng = np.random.default_rng(0)
    mats = {k: rng.normal(0, 300, (3, 4)) for k in ("P0", "P1", "P2", "P3", "Tr")}
    kitti.write_odometry_calib(tmp_path / "calib.txt", mats, labels=labels)
    back = kitti.read_odometry_calib(tmp_path / "calib.txt")
    assert list(back) == list(mats)
    for k in mats:
        np.testing.assert_array_equal(back[k], mats[k])


def test_times_round_trip(tmp_path: Path) -> None:
    t = np.cumsum(np.random.default_rng(1).uniform(0.09, 0.11, 50))
    kitti.write_times(tmp_path / "times.txt", t)
    np.testing.assert_array_equal(kitti.read_times(tmp_path / "times.txt"), t)


def test_poses_round_trip(tmp_path: Path) -> None:
    T = _rand_T(np.random.default_rng(2), 30)
    kitti.write_poses(tmp_path / "00.txt", T)
    np.testing.assert_array_equal(kitti.read_poses(tmp_path / "00.txt"), T)


def test_raw_timestamps_round_trip_keeps_ns(tmp_path: Path) -> None:
    t0 = np.datetime64("2011-09-30T12:08:26.521831936", "ns").astype(np.int64)
    t_ns = t0 + np.cumsum(np.random.default_rng(3).integers(90_000_000, 110_000_000, 40))
    kitti.write_raw_timestamps(tmp_path / "timestamps.txt", t_ns)
    np.testing.assert_array_equal(kitti.read_raw_timestamps_ns(tmp_path / "timestamps.txt"),
                                  t_ns)
    t_s = kitti.read_raw_timestamps(tmp_path / "timestamps.txt")
    np.testing.assert_allclose(t_s, (t_ns - t_ns[0]) * 1e-9, rtol=0, atol=1e-12)
    line = (tmp_path / "timestamps.txt").read_text().splitlines()[0]
    assert len(line) == len("2011-09-30 12:08:26.521831936")


def test_oxts_round_trip(tmp_path: Path) -> None:
    rec = np.random.default_rng(4).normal(0, 10, (12, 30))
    kitti.write_oxts(tmp_path / "oxts", rec)
    np.testing.assert_array_equal(kitti.read_oxts(tmp_path / "oxts"), rec)
    assert (tmp_path / "oxts" / "data" / "0000000011.txt").is_file()


def test_raw_calib_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    cal = kitti.RectifiedCamCalib((1241, 376), rng.normal(0, 100, (3, 4)),
                                  rng.normal(0, 100, (3, 4)), rot_from_rpy(0.01, -0.02, 0.03)[0])
    kitti.write_cam_to_cam(tmp_path / "calib_cam_to_cam.txt", cal)
    back = kitti.read_cam_to_cam(tmp_path / "calib_cam_to_cam.txt")
    assert back.image_size_px == (1241, 376)
    for name in ("P_rect_00", "P_rect_01", "R_rect_00"):
        np.testing.assert_array_equal(getattr(back, name), getattr(cal, name))
    T = _rand_T(rng, 1)[0]
    kitti.write_rigid_calib(tmp_path / "calib_imu_to_velo.txt", T)
    np.testing.assert_array_equal(kitti.read_rigid_calib(tmp_path / "calib_imu_to_velo.txt"), T)


def test_png_round_trip_is_deterministic(tmp_path: Path) -> None:
    img = np.random.default_rng(6).integers(0, 256, (37, 53), dtype=np.uint8)
    write_gray_png(tmp_path / "a.png", img)
    write_gray_png(tmp_path / "b.png", img)
    np.testing.assert_array_equal(read_gray(tmp_path / "a.png"), img)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert png_size_px(tmp_path / "a.png") == (53, 37)


# ------------------------------------------------------------------------- real excerpts
@pytest.mark.kitti
def test_real_odometry_calib_without_labels(kitti_root: Path) -> None:
    P = kitti.read_odometry_calib(kitti_root / SEQ06 / "calib.txt")
    assert set(P) == {"P0", "P1"}
    cal = kitti.stereo_calib_from_projections(P["P0"], P["P1"], (1226, 370))
    assert cal.baseline_m == pytest.approx(0.537, abs=1e-3)
    assert cal.fx == pytest.approx(707.0912)


@pytest.mark.kitti
def test_real_times_poses_oxts(kitti_root: Path) -> None:
    t = kitti.read_times(kitti_root / SEQ06 / "times.txt")
    assert len(t) == 1101 and t[0] == 0.0
    T = kitti.read_poses(kitti_root / "odometry/dataset/poses/06.txt")
    assert T.shape == (1101, 4, 4)
    np.testing.assert_allclose(T[0], np.eye(4), atol=1e-9)
    rec = kitti.read_oxts(kitti_root / DRIVE0020 / "oxts")
    assert rec.shape == (1104, 30)
    assert 48.9 < rec[0, 0] < 49.1 and 8.3 < rec[0, 1] < 8.5
    assert np.all(np.linalg.norm(rec[:, 11:14], axis=1) > 8.0)  # gravity on the accelerometer
    t_ns = kitti.read_raw_timestamps_ns(kitti_root / DRIVE0020 / "oxts/timestamps.txt")
    assert len(t_ns) == 1104
    assert str(t_ns[0].astype("datetime64[ns]")) == "2011-09-30T12:08:26.521831936"


def _provenance_T(kitti_root: Path, date: str) -> np.ndarray:
    lines = (kitti_root / "raw/CALIB_PROVENANCE.txt").read_text().splitlines()
    i = next(k for k, s in enumerate(lines)
             if "Derived for convenience" in s) + 1
    i = next(k for k in range(i, len(lines)) if lines[k].strip() == f"{date}:")
    rows = [np.array(lines[i + r].split(), dtype=float) for r in (1, 2, 3)]
    return np.vstack(rows + [np.array([0, 0, 0, 1.0])])


@pytest.mark.kitti
@pytest.mark.parametrize("date", ["2011_09_30", "2011_10_03"])
def test_real_T_cam0_imu_matches_provenance(kitti_root: Path, date: str) -> None:
    """The provenance's product of KITTI's matrices is a rotation only to ~1e-7; the reader
    keeps its nearest rotation (measured: 7e-8 and 9e-8 from the product, 4e-13 and 1.4e-13
    from its projection)."""
    cal = kitti.read_raw_calib(kitti_root / "raw" / date)
    T = _provenance_T(kitti_root, date)
    np.testing.assert_allclose(cal.T_cam0_imu, T, atol=1.2e-7)
    np.testing.assert_allclose(cal.T_cam0_imu[:3, :3], nearest_rotation(T[:3, :3]), atol=1e-12)
    np.testing.assert_allclose(cal.T_cam0_imu[:3, 3], T[:3, 3], atol=0)
    assert cal.baseline_m == pytest.approx(0.5371, abs=1e-4)


@pytest.mark.kitti
def test_real_2011_09_26_calib_with_all_keys(kitti_root: Path) -> None:
    cal = kitti.read_raw_calib(kitti_root / "raw/2011_09_26")
    assert cal.image_size_px == (1242, 375)
    assert cal.fx == pytest.approx(721.5377)
    assert cal.baseline_m == pytest.approx(387.5744 / 721.5377)
    R = cal.T_cam0_imu[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-15)
    # the IMU sits behind and below cam0
    assert cal.T_cam0_imu[2, 3] < -0.5 and cal.T_cam0_imu[1, 3] > 0.5


# ------------------------------------------------------------------------ malformed input
def _expect(match: str, fn, *args) -> DataFormatError:
    with pytest.raises(DataFormatError, match=match) as info:
        fn(*args)
    return info.value


def test_missing_folder(tmp_path: Path) -> None:
    err = _expect("missing folder", kitti.read_oxts, tmp_path / "nope")
    assert str(tmp_path / "nope" / "data") in str(err)
    assert os.listdir(tmp_path) == []


def test_calib_missing_P1(tmp_path: Path) -> None:
    f = tmp_path / "calib.txt"
    f.write_text("P0: " + " ".join(["1"] * 12) + "\nP2: " + " ".join(["1"] * 12) + "\n")
    before = _snapshot(tmp_path)
    err = _expect("lacks P1", kitti.read_odometry_calib, f)
    assert str(f) in str(err)
    assert _snapshot(tmp_path) == before


def test_pose_line_with_11_values(tmp_path: Path) -> None:
    f = tmp_path / "06.txt"
    kitti.write_poses(f, np.tile(np.eye(4), (3, 1, 1)))
    lines = f.read_text().splitlines()
    lines[1] = " ".join(lines[1].split()[:11])
    f.write_text("\n".join(lines) + "\n")
    before = _snapshot(tmp_path)
    err = _expect("expected 12 values, got 11", kitti.read_poses, f)
    assert err.path == f and err.line == 2 and f"{f}:2" in str(err)
    assert _snapshot(tmp_path) == before


def test_non_monotonic_timestamps(tmp_path: Path) -> None:
    f = tmp_path / "timestamps.txt"
    f.write_text("2011-09-30 12:00:00.000000000\n2011-09-30 12:00:00.100000000\n"
                 "2011-09-30 12:00:00.050000000\n")
    err = _expect("not strictly increasing", kitti.read_raw_timestamps_ns, f)
    assert err.line == 3 and f"{f}:3" in str(err)
    g = tmp_path / "times.txt"
    g.write_text("0.0\n0.1\n0.1\n")
    assert _expect("not strictly increasing", kitti.read_times, g).line == 3


def test_bad_timestamp_text(tmp_path: Path) -> None:
    f = tmp_path / "timestamps.txt"
    f.write_text("2011-09-30 12:00:00.000000000\n12:00:01\n")
    assert _expect("bad timestamp", kitti.read_raw_timestamps_ns, f).line == 2


@pytest.mark.parametrize("case", ["nan", "29"])
def test_bad_oxts_line(tmp_path: Path, case: str) -> None:
    rec = np.ones((3, 30))
    kitti.write_oxts(tmp_path / "oxts", rec)
    f = tmp_path / "oxts" / "data" / "0000000001.txt"
    vals = f.read_text().split()
    vals = vals[:29] if case == "29" else ["nan"] + vals[1:]
    f.write_text(" ".join(vals) + "\n")
    before = _snapshot(tmp_path)
    match = "expected 30 values, got 29" if case == "29" else "non-finite"
    err = _expect(match, kitti.read_oxts, tmp_path / "oxts")
    assert err.path == f and err.line == 1 and f"{f}:1" in str(err)
    assert _snapshot(tmp_path) == before


def test_unreadable_png(tmp_path: Path) -> None:
    f = tmp_path / "000000.png"
    f.write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    err = _expect("unreadable image", read_gray, f)
    assert str(f) in str(err)
    assert _expect("unreadable image", read_gray, tmp_path / "missing.png").path is not None


def test_cam_to_cam_missing_key(tmp_path: Path) -> None:
    f = tmp_path / "calib_cam_to_cam.txt"
    kitti.write_calib_file(f, {"S_rect_00": np.array([10.0, 10.0]),
                               "P_rect_00": np.zeros(12), "R_rect_00": np.eye(3)})
    err = _expect("missing key 'P_rect_01'", kitti.read_cam_to_cam, f)
    assert str(f) in str(err)


def test_calib_line_without_colon(tmp_path: Path) -> None:
    f = tmp_path / "calib_imu_to_velo.txt"
    f.write_text("calib_time: x\nR 1 0 0 0 1 0 0 0 1\nT: 0 0 0\n")
    assert _expect("key: values", kitti.read_rigid_calib, f).line == 2
