"""The dataset config's folders: a missing root, sequence, date or drive is named, with what
is there; ``sequence=6`` is ``06`` and ``drive=20`` is ``0020``."""

from __future__ import annotations

from pathlib import Path

import pytest

from odofuse.data.open import check_location, dataset_contents, normalize_dataset
from odofuse.errors import ConfigError


def _odo(root: Path | str | None, sequence: object = "06") -> dict:
    return {"name": "kitti_odometry", "root": None if root is None else str(root),
            "sequence": sequence, "raw_root": None, "first": 0, "last": None, "step": 1}


def _raw(root: Path | str | None, drive: object, date: object = "2011_09_26") -> dict:
    return {"name": "kitti_raw", "root": None if root is None else str(root), "date": date,
            "drive": drive, "first": 0, "last": None, "step": 1}


@pytest.fixture
def odometry(tmp_path: Path) -> Path:
    root = tmp_path / "odometry"
    for seq in ("06", "09"):
        for cam in ("image_0", "image_1"):
            (root / "dataset" / "sequences" / seq / cam).mkdir(parents=True)
    (root / "dataset" / "poses").mkdir()
    return root


@pytest.fixture
def raw(tmp_path: Path) -> Path:
    root = tmp_path / "raw"
    for date, drive in (("2011_09_26", "0001"), ("2011_09_26", "0005"), ("2011_09_28", "0016")):
        (root / date / f"{date}_drive_{drive}_sync" / "oxts").mkdir(parents=True)
    (root / "2011_09_26" / "calib_cam_to_cam.txt").write_text("")
    return root


def _message(ds: dict) -> str:
    with pytest.raises(ConfigError) as info:
        dataset_contents(ds)
    return str(info.value)


def test_missing_sequence_is_named_with_the_sequences_there(odometry: Path) -> None:
    msg = _message(_odo(odometry, "07"))
    assert msg == (f"dataset.sequence: sequence 07 not found under "
                   f"{odometry / 'dataset' / 'sequences'}; found: 06, 09")
    assert "sensor" not in msg  # not sent to change the sensors


def test_sequence_number_reads_as_two_digits(odometry: Path) -> None:
    assert normalize_dataset(_odo(odometry, 6))["sequence"] == "06"
    assert normalize_dataset(_odo(odometry, "9"))["sequence"] == "09"
    assert normalize_dataset(_odo(odometry, "10"))["sequence"] == "10"
    contents = dataset_contents(_odo(odometry, 6))
    assert contents.images and not contents.ground_truth


def test_odometry_root_without_sequences_lists_what_it_holds(odometry: Path) -> None:
    (odometry / "notes.txt").write_text("")
    msg = _message(_odo(odometry / "dataset" / "poses"))
    assert msg.startswith(f"dataset.root: no KITTI odometry sequences under "
                          f"{odometry / 'dataset' / 'poses'}")
    assert msg.endswith("holds nothing")
    msg = _message(_odo(odometry / "elsewhere" / "odometry"))
    assert msg == (f"dataset.root: {odometry / 'elsewhere' / 'odometry'} does not exist "
                   f"({odometry} holds: dataset, notes.txt)")


@pytest.mark.parametrize("root", [None, "", "  "])
def test_empty_root_says_which_folder_is_wanted(root: str | None) -> None:
    msg = _message(_odo(root))
    assert msg.startswith("dataset.root: " + ("unset" if root is None else "empty"))
    assert "dataset/sequences/NN" in msg
    msg = _message(_raw(root, "0001"))
    assert "dataset.root:" in msg and "<date>_drive_<drive>_sync" in msg


def test_missing_raw_drive_lists_the_drives_of_that_date(raw: Path) -> None:
    msg = _message(_raw(raw, "0999"))
    assert msg == (f"dataset.drive: drive 0999 (2011_09_26_drive_0999_sync) not found under "
                   f"{raw / '2011_09_26'}; found: 0001, 0005")
    msg = _message(_raw(raw, "2011_09_28/0001"))
    assert msg.endswith("; found: 0016")


def test_missing_raw_date_lists_the_dates(raw: Path) -> None:
    msg = _message(_raw(raw, "2011_09_29/0001"))
    assert msg == f"dataset.date: no date folder 2011_09_29 under {raw}; found: 2011_09_26, " \
                  "2011_09_28"
    assert _message(_raw(raw, "0001", date=20110929)).startswith(
        "dataset.date: no date folder 2011_09_29")


def test_raw_root_without_drives_lists_what_it_holds(raw: Path) -> None:
    msg = _message(_raw(raw / "2011_09_26", "0001"))
    assert msg.startswith(f"dataset.root: no KITTI raw drives under {raw / '2011_09_26'}")
    assert msg.endswith("holds: 2011_09_26_drive_0001_sync, 2011_09_26_drive_0005_sync, "
                        "calib_cam_to_cam.txt")
    with pytest.raises(ConfigError, match="is a file, not a folder"):
        check_location(_raw(raw / "2011_09_26" / "calib_cam_to_cam.txt", "0001"))


def test_drive_number_reads_as_four_digits(raw: Path) -> None:
    assert normalize_dataset(_raw(raw, 1))["drive"] == "0001"
    assert normalize_dataset(_raw(raw, "2011_09_28/16"))["drive"] == "2011_09_28/0016"
    assert normalize_dataset(_raw(raw, "0005", date=20110926))["date"] == "2011_09_26"
    contents = dataset_contents(_raw(raw, 5))
    assert contents.imu_gps and not contents.images
    assert "an OXTS-only drive" in contents.missing["images"]
    assert "holds: oxts" in contents.missing["images"]


def test_raw_root_of_an_odometry_sequence_must_hold_its_drive(odometry: Path,
                                                              raw: Path) -> None:
    ds = {**_odo(odometry, "06"), "raw_root": str(raw)}
    msg = _message(ds)
    oxts = raw / "2011_09_30" / "2011_09_30_drive_0020_sync" / "oxts"
    assert msg == (f"dataset.raw_root: sequence 06 is raw drive 2011_09_30_drive_0020, but "
                   f"{oxts} is not there; {raw} holds: 2011_09_26, 2011_09_28")
    assert _message({**ds, "raw_root": str(raw / "nope")}).startswith(
        f"dataset.raw_root: {raw / 'nope'} does not exist ({raw} holds: 2011_09_26")
    oxts.mkdir(parents=True)
    assert dataset_contents(ds).imu_gps
    # a sequence cut from no raw drive needs none (vision alone still runs)
    (odometry / "dataset" / "sequences" / "11" / "image_0").mkdir(parents=True)
    (odometry / "dataset" / "sequences" / "11" / "image_1").mkdir()
    assert not dataset_contents({**ds, "sequence": "11"}).imu_gps
