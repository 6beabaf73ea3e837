"""Position covariance files: exact round trip, the frame header, one test per malformed case."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.core.consistency import PositionCovariance
from odofuse.errors import DataFormatError, OdofuseError
from odofuse.io.covariance_files import (
    covariance_files,
    covariance_text,
    read_covariance,
    write_covariance,
)


def _cov(n: int = 20, seed: int = 0, anchor: float | None = None) -> PositionCovariance:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, 3, 3)) * 0.3
    C = A @ np.swapaxes(A, -1, -2)
    t = 1.3e9 + np.cumsum(rng.uniform(0.05, 0.15, n))
    return PositionCovariance(t, C, "cam0_first", "cam0", anchor)


def test_round_trip_is_exact(tmp_path: Path) -> None:
    cov = _cov(anchor=1.3e9 + 0.1)
    path = tmp_path / "vision_imu.cov.txt"
    write_covariance(path, cov)
    back = read_covariance(path)
    np.testing.assert_array_equal(back.t_s, cov.t_s)
    np.testing.assert_array_equal(back.cov_m2, cov.cov_m2)
    assert (back.world, back.body, back.anchor_t_s) == ("cam0_first", "cam0", 1.3e9 + 0.1)
    text = path.read_text()
    assert text.startswith("# position covariance (m^2) of cam0 in cam0_first")
    assert len(text.splitlines()) == 2 + len(cov.t_s)
    assert len(text.splitlines()[2].split()) == 7


def test_absolute_header_and_frames_without_covariance(tmp_path: Path) -> None:
    cov = _cov(5)
    C = np.array(cov.cov_m2)
    C[2] = np.nan
    text = covariance_text(PositionCovariance(cov.t_s, C, "level", "imu"))
    assert "# frame world=level body=imu relative_to_t_s=none" in text
    path = tmp_path / "c.txt"
    path.write_text(text)
    back = read_covariance(path)
    assert back.anchor_t_s is None and len(back.t_s) == 4  # the NaN frame is left out
    np.testing.assert_array_equal(back.t_s, np.delete(cov.t_s, 2))


def test_a_file_of_another_tool_without_frame_line(tmp_path: Path) -> None:
    path = tmp_path / "c.txt"
    path.write_text("\n0.0, 1, 0, 0, 1, 0, 1\n0.1\t2 0.5 0 2 0 2\n")
    back = read_covariance(path)
    assert (back.world, back.body) == ("unknown", "unknown")
    np.testing.assert_array_equal(back.cov_m2[1], [[2, 0.5, 0], [0.5, 2, 0], [0, 0, 2]])


def test_run_folder_names() -> None:
    files = covariance_files({"imu_gps": _cov(3), "imu_gps.causal": _cov(3, 1)})
    assert sorted(files) == ["trajectories/imu_gps.causal.cov.txt",
                             "trajectories/imu_gps.cov.txt"]


def test_asymmetric_covariance_is_not_written() -> None:
    cov = _cov(3)
    C = np.array(cov.cov_m2)
    C[1, 0, 2] += 1.0
    with pytest.raises(OdofuseError, match="symmetric"):
        covariance_text(PositionCovariance(cov.t_s, C, "level", "imu"))


@pytest.mark.parametrize(("text", "match", "line"), [
    ("# c\n0.0 1 0 0 1 0\n", "6 values, expected 7", 2),
    ("0.0 1 0 0 1 0 1\n0.1 1 0 0 x 0 1\n", "non-numeric", 2),
    ("0.0 1 0 0 1 0 nan\n", "non-finite", 1),
    ("0.0 1 0 0 1 0 1\n0.0 1 0 0 1 0 1\n", "not after", 2),
    ("0.0 1 0 0 1 0 -1\n", "positive semi-definite", 1),
    ("0.0 1 2 0 1 0 1\n", "positive semi-definite", 1),
    ("# frame world=level body=imu relative_to_t_s=soon\n0.0 1 0 0 1 0 1\n",
     "relative_to_t_s", 1),
])
def test_malformed_lines_name_file_and_line(tmp_path: Path, text: str, match: str,
                                            line: int) -> None:
    path = tmp_path / "bad.cov.txt"
    path.write_text(text)
    with pytest.raises(DataFormatError, match=match) as info:
        read_covariance(path)
    assert info.value.line == line and f"bad.cov.txt:{line}" in str(info.value)


@pytest.mark.parametrize("text", ["", "# only a comment\n\n"])
def test_no_rows(tmp_path: Path, text: str) -> None:
    path = tmp_path / "empty.cov.txt"
    path.write_text(text)
    with pytest.raises(DataFormatError, match="no covariance rows"):
        read_covariance(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="cannot read"):
        read_covariance(tmp_path / "absent.cov.txt")
