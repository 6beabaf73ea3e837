"""``odofuse-kitti2bag``: a KITTI raw drive written as a bag that ``dataset=rosbag`` reads as
``dataset=kitti_raw`` reads the folders; input errors in one line with exit 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.bag_cli import main
from odofuse.data.loaders import load_kitti_raw
from odofuse.data.rosbag import KITTI2BAG_TOPICS, load_rosbag


def test_writes_a_bag_that_reads_as_the_drive(kitti_root: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bags" / "d0020"
    assert main([str(kitti_root / "raw"), "2011_09_30", "0020", str(out), "--storage",
                 "sqlite3", "--no-images"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    seq = load_rosbag(out, KITTI2BAG_TOPICS)
    ref = load_kitti_raw(kitti_root / "raw", "2011_09_30", "0020")
    np.testing.assert_array_equal(seq.t_s, ref.t_s)
    np.testing.assert_allclose(seq.gps.lla_deg_deg_m, ref.gps.lla_deg_deg_m, rtol=0, atol=1e-12)
    assert seq.frames is None  # --no-images


def test_input_errors_are_one_line_with_exit_2(kitti_root: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path), "2011_09_30", "0020", str(tmp_path / "a.bag")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("odofuse-kitti2bag: ") and "\n" not in err and "oxts" in err
    assert not (tmp_path / "a.bag").exists()
    existing = tmp_path / "b.bag"
    existing.write_text("x")
    assert main([str(kitti_root / "raw"), "2011_09_30", "0020", str(existing)]) == 2
    assert "exists already" in capsys.readouterr().err
    assert existing.read_text() == "x"
