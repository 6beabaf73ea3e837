"""KITTI / TUM trajectory files: round trips, evo compatibility, one test per malformed case."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geometry import make_T, so3_exp
from odofuse.core.types import Trajectory
from odofuse.errors import DataFormatError
from odofuse.io.trajectory_files import (
    detect_trajectory_format,
    read_kitti_poses,
    read_kitti_trajectory,
    read_tum,
    write_kitti_poses,
    write_tum,
)

evo_file = pytest.importorskip("evo.tools.file_interface")


def _traj(seed: int = 0, n: int = 25) -> Trajectory:
    rng = np.random.default_rng(seed)
    T = make_T(so3_exp(rng.normal(0, 1, (n, 3))), rng.normal(0, 100, (n, 3)))
    t = 1.3e9 + np.cumsum(rng.uniform(0.05, 0.15, n))
    return Trajectory(t, T, "world", "imu")


def test_kitti_round_trip_is_exact(tmp_path: Path) -> None:
    T = _traj().T_world_body
    path = tmp_path / "poses.txt"
    write_kitti_poses(path, T)
    np.testing.assert_array_equal(read_kitti_poses(path), T)
    evo_T = np.array(evo_file.read_kitti_poses_file(str(path)).poses_se3)
    np.testing.assert_array_equal(evo_T, T)


def test_tum_round_trip_and_evo_reads_it(tmp_path: Path) -> None:
    traj = _traj(1)
    path = tmp_path / "traj.tum"
    write_tum(path, traj)
    back = read_tum(path, "world", "imu")
    np.testing.assert_array_equal(back.t_s, traj.t_s)
    np.testing.assert_array_equal(back.p_world_m, traj.p_world_m)
    np.testing.assert_allclose(back.R_world_body, traj.R_world_body, atol=1e-14)
    evo_traj = evo_file.read_tum_trajectory_file(str(path))
    np.testing.assert_array_equal(evo_traj.timestamps, traj.t_s)
    np.testing.assert_allclose(np.array(evo_traj.poses_se3), traj.T_world_body, atol=1e-14)


def test_reads_what_evo_writes(tmp_path: Path) -> None:
    from evo.core.trajectory import PoseTrajectory3D

    traj = _traj(2)
    e = PoseTrajectory3D(poses_se3=list(traj.T_world_body), timestamps=traj.t_s)
    evo_file.write_tum_trajectory_file(str(tmp_path / "e.tum"), e)
    evo_file.write_kitti_poses_file(str(tmp_path / "e.txt"), e)
    np.testing.assert_allclose(
        read_tum(tmp_path / "e.tum").T_world_body, traj.T_world_body, atol=1e-12
    )
    np.testing.assert_array_equal(read_kitti_poses(tmp_path / "e.txt"), np.array(e.poses_se3))


def test_comments_blank_lines_tabs_and_commas(tmp_path: Path) -> None:
    path = tmp_path / "p.txt"
    row = "1 0 0 1.5 0 1 0 2 0 0 1 3"
    path.write_text(
        f"# header\n\n{row}\n   \n{row.replace(' ', chr(9))}\n"
        f"{row.replace(' ', ', ')}\n# trailing comment\n"
    )
    T = read_kitti_poses(path)
    assert T.shape == (3, 4, 4)
    np.testing.assert_array_equal(T[:, :3, 3], [[1.5, 2, 3]] * 3)
    np.testing.assert_array_equal(T[:, 3], [[0, 0, 0, 1]] * 3)


def test_read_kitti_trajectory_times(kitti_root: Path) -> None:
    traj = read_kitti_trajectory(kitti_root / "odometry/dataset/poses/06.txt")
    assert len(traj) == 1101 and traj.world == "cam0_first"
    assert traj.t_s[10] == pytest.approx(1.0)
    with pytest.raises(DataFormatError, match="timestamps"):
        read_kitti_trajectory(kitti_root / "odometry/dataset/poses/06.txt", t_s=np.arange(5.0))


# --------------------------------------------------------------------------- malformed
GOOD_K = "1 0 0 0 0 1 0 0 0 0 1 0"
GOOD_T = "0.0 1 2 3 0 0 0 1"


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ("1 0 0 0 0 1 0 0 0 0 1", "11 values, expected 12"),
        ("1 0 0 0 0 1 0 0 0 0 1 0 7", "13 values, expected 12"),
        ("1 0 0 nan 0 1 0 0 0 0 1 0", "non-finite"),
        ("1 0 0 inf 0 1 0 0 0 0 1 0", "non-finite"),
        ("1 0 0 x 0 1 0 0 0 0 1 0", "non-numeric"),
    ],
    ids=["11_values", "13_values", "nan", "inf", "non_numeric"],
)
def test_kitti_malformed_line_names_file_and_line(tmp_path: Path, bad: str, match: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(f"# comment\n{GOOD_K}\n\n{bad}\n{GOOD_K}\n")
    with pytest.raises(DataFormatError, match=match) as info:
        read_kitti_poses(path)
    assert info.value.line == 4
    assert f"{path}:4:" in str(info.value)


@pytest.mark.parametrize(
    ("bad", "match", "line"),
    [
        ("1.0 1 2 3 0 0 1", "7 values, expected 8", 3),
        ("1.0 1 2 nan 0 0 0 1", "non-finite", 3),
        ("1.0 1 2 3 0 0 0 one", "non-numeric", 3),
        ("1.0 1 2 3 0 0 0 0", "zero quaternion", 3),
        ("0.0 1 2 3 0 0 0 1", "not strictly increasing", 3),
    ],
    ids=["7_values", "nan", "non_numeric", "zero_quat", "time_not_increasing"],
)
def test_tum_malformed_line_names_file_and_line(
    tmp_path: Path, bad: str, match: str, line: int
) -> None:
    path = tmp_path / "bad.tum"
    path.write_text(f"# t x y z qx qy qz qw\n{GOOD_T}\n{bad}\n")
    with pytest.raises(DataFormatError, match=match) as info:
        read_tum(path)
    assert info.value.line == line
    assert str(path) in str(info.value)


def test_missing_and_empty_files(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="cannot read"):
        read_kitti_poses(tmp_path / "absent.txt")
    (tmp_path / "empty.txt").write_text("# only a comment\n\n")
    with pytest.raises(DataFormatError, match="no TUM rows"):
        read_tum(tmp_path / "empty.txt")


def test_tum_quaternion_is_normalised(tmp_path: Path) -> None:
    path = tmp_path / "q.tum"
    path.write_text("0 0 0 0 0 0 0 2\n1 0 0 0 0 0 0.7071 0.7071\n")
    traj = read_tum(path)
    np.testing.assert_allclose(traj.R_world_body[0], np.eye(3))
    np.testing.assert_allclose(traj.R_world_body[1], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


def test_format_detected_from_the_first_data_line(tmp_path: Path) -> None:
    traj = _traj(3, 5)
    write_kitti_poses(tmp_path / "k.txt", traj.T_world_body)
    write_tum(tmp_path / "t.txt", traj)
    assert detect_trajectory_format(tmp_path / "k.txt") == ("kitti", 1)
    assert detect_trajectory_format(tmp_path / "t.txt") == ("tum", 1)
    (tmp_path / "c.txt").write_text("# t x y z qx qy qz qw\n\n" + (tmp_path / "t.txt").read_text())
    assert detect_trajectory_format(tmp_path / "c.txt") == ("tum", 3)


@pytest.mark.parametrize(("text", "match"), [
    ("1 2 3\n", r"bad\.txt:1: line has 3 values: neither a KITTI pose file"),
    ("# only a comment\n\n", r"bad\.txt: no trajectory rows"),
    ("#h\n0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16\n", r"bad\.txt:2: line has 17 values"),
])
def test_format_detection_rejects_other_files(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "bad.txt").write_text(text)
    with pytest.raises(DataFormatError, match=match):
        detect_trajectory_format(tmp_path / "bad.txt")
    with pytest.raises(DataFormatError, match=r"missing\.txt: cannot read trajectory file"):
        detect_trajectory_format(tmp_path / "missing.txt")
