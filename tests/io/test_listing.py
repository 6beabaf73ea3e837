"""What a folder holds, for the errors about a missing file or folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from odofuse.errors import DataFormatError
from odofuse.io import kitti
from odofuse.io.listing import found_in, nearest_listing


def test_found_in_lists_sorted_visible_names_and_counts_the_rest(tmp_path: Path) -> None:
    assert found_in(tmp_path / "nope") == "no such folder"
    assert found_in(tmp_path) == "it holds nothing"
    for name in ("b.txt", "a", ".hidden", *(f"f{k:02d}" for k in range(20))):
        (tmp_path / name).mkdir() if "." not in name else (tmp_path / name).write_text("")
    assert found_in(tmp_path, limit=3) == "found: a, b.txt, f00 ... and 19 more"
    assert found_in(tmp_path, keep=Path.is_file) == "found: b.txt"
    assert found_in(tmp_path, keep=lambda p: p.name == "zz") == "none there"
    assert found_in(tmp_path, keep=lambda p: p.name == "a",
                    name=lambda p: p.name.upper()) == "found: A"


def test_nearest_listing_climbs_to_an_existing_folder(tmp_path: Path) -> None:
    (tmp_path / "x").write_text("")
    assert nearest_listing(tmp_path / "a" / "b" / "c.txt") == f"{tmp_path} holds: x"
    (tmp_path / "a").mkdir()
    assert nearest_listing(tmp_path / "a" / "c.txt") == f"{tmp_path / 'a'} holds nothing"


def test_missing_file_says_what_its_folder_holds(tmp_path: Path) -> None:
    seq = tmp_path / "06"
    (seq / "image_0").mkdir(parents=True)
    (seq / "calib.txt").write_text("")
    with pytest.raises(DataFormatError) as info:
        kitti.read_times(seq / "times.txt")
    assert str(info.value) == f"{seq / 'times.txt'}: missing file ({seq} holds: calib.txt, " \
                              "image_0)"
    with pytest.raises(DataFormatError) as info:
        kitti.read_oxts(seq / "oxts")
    assert str(info.value) == f"{seq / 'oxts' / 'data'}: missing folder ({seq} holds: " \
                              "calib.txt, image_0)"
