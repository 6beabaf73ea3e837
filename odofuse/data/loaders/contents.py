"""What a KITTI folder provides, from its layout alone (nothing is read), and where drives are.

:class:`DatasetContents` is what every dataset's probe returns (KITTI here, EuRoC and ROS
bags in their own modules); :data:`ODOMETRY_TO_RAW` maps a KITTI odometry sequence to the
raw drive it was cut from.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from odofuse.io.listing import holds
from odofuse.io.speed_files import SPEED_FILE

__all__ = [
    "ODOMETRY_TO_RAW",
    "DatasetContents",
    "RawDriveRange",
    "list_odometry_sequences",
    "list_raw_drives",
    "odometry_base",
    "odometry_contents",
    "raw_contents",
]


@dataclasses.dataclass(frozen=True)
class RawDriveRange:
    """The raw drive an odometry sequence was cut from: frames ``start..end`` (inclusive)."""

    date: str
    drive: str
    start: int
    end: int


ODOMETRY_TO_RAW: dict[str, RawDriveRange] = {
    "00": RawDriveRange("2011_10_03", "0027", 0, 4540),
    "01": RawDriveRange("2011_10_03", "0042", 0, 1100),
    "02": RawDriveRange("2011_10_03", "0034", 0, 4660),
    "04": RawDriveRange("2011_09_30", "0016", 0, 270),
    "05": RawDriveRange("2011_09_30", "0018", 0, 2760),
    "06": RawDriveRange("2011_09_30", "0020", 0, 1100),
    "07": RawDriveRange("2011_09_30", "0027", 0, 1100),
    "08": RawDriveRange("2011_09_30", "0028", 1100, 5170),
    "09": RawDriveRange("2011_09_30", "0033", 0, 1590),
    "10": RawDriveRange("2011_09_30", "0034", 0, 1200),
}
"""KITTI odometry devkit mapping (``readme.txt``); sequence 03 has no raw drive."""


@dataclasses.dataclass(frozen=True)
class DatasetContents:
    """What a drive on disk provides, from its folder layout alone (nothing is read).

    ``missing`` says, per absent kind (``"images"``, ``"imu_gps"``, ``"ground_truth"``,
    ``"speed"``), why it is absent, naming the folder or file looked for. ``speed``: a
    vehicle-speed sensor (the synthetic drive's wheel speed; KITTI has none). ``imu``: IMU
    samples, for a dataset that records them without GPS (EuRoC); None where IMU and GPS
    come together (``imu_gps``).
    """

    images: bool
    imu_gps: bool
    ground_truth: bool
    missing: dict[str, str] = dataclasses.field(default_factory=dict)
    speed: bool = False
    imu: bool | None = None


def odometry_base(root: Path) -> Path:
    """The folder holding ``sequences/`` and ``poses/``: ``root/dataset`` (the layout of the
    KITTI download) or ``root`` itself when it already is that folder."""
    root = Path(root)
    if not (root / "dataset" / "sequences").is_dir() and (root / "sequences").is_dir():
        return root
    return root / "dataset"


def odometry_contents(root: Path, sequence: str, raw_root: Path | None) -> DatasetContents:
    """:class:`DatasetContents` of KITTI odometry sequence ``sequence`` under ``root``."""
    base = odometry_base(root)
    seq_dir = base / "sequences" / sequence
    missing: dict[str, str] = {}
    images = (seq_dir / "image_0").is_dir() and (seq_dir / "image_1").is_dir()
    if not images:
        missing["images"] = (f"no {seq_dir / 'image_0'} and {seq_dir / 'image_1'} "
                             f"({seq_dir} {holds(seq_dir)})")
    poses = base / "poses" / f"{sequence}.txt"
    if not poses.is_file():
        missing["ground_truth"] = f"no {poses}"
    imu_gps = False
    if raw_root is None:
        missing["imu_gps"] = ("dataset.raw_root is not set (the KITTI raw root holding "
                              "<date>/<date>_drive_<drive>_sync/oxts)")
    elif sequence not in ODOMETRY_TO_RAW:
        missing["imu_gps"] = f"odometry sequence {sequence} has no KITTI raw drive"
    else:
        r = ODOMETRY_TO_RAW[sequence]
        oxts = Path(raw_root) / r.date / f"{r.date}_drive_{r.drive}_sync" / "oxts"
        imu_gps = oxts.is_dir()
        if not imu_gps:
            missing["imu_gps"] = f"no {oxts} (sequence {sequence} is raw drive {r.drive})"
    return DatasetContents(images, imu_gps, poses.is_file(), missing)


def raw_contents(root: Path, date: str, drive: str) -> DatasetContents:
    """:class:`DatasetContents` of KITTI raw drive ``<date>_drive_<drive>_sync``."""
    drive_dir = Path(root) / date / f"{date}_drive_{drive}_sync"
    missing: dict[str, str] = {}
    images = (drive_dir / "image_00").is_dir() and (drive_dir / "image_01").is_dir()
    if not images:
        missing["images"] = f"no {drive_dir / 'image_00'} and {drive_dir / 'image_01'} " \
                            f"(an OXTS-only drive: {drive_dir} {holds(drive_dir)})"
    oxts = (drive_dir / "oxts").is_dir()
    if not oxts:
        missing["imu_gps"] = missing["ground_truth"] = \
            f"no {drive_dir / 'oxts'} ({drive_dir} {holds(drive_dir)})"
    speed = (drive_dir / SPEED_FILE).is_file()
    if not speed:
        missing["speed"] = f"no {drive_dir / SPEED_FILE} (KITTI records no vehicle speed)"
    return DatasetContents(images, oxts, oxts, missing, speed=speed)


def list_raw_drives(root: Path) -> list[str]:
    """Every KITTI raw synced drive under ``root`` with OXTS, as ``DATE/DRIVE`` (sorted).

    Looks for ``root/<date>/<date>_drive_<drive>_sync/oxts`` (the usual raw download).
    """
    out = []
    for oxts in sorted(Path(root).glob("*/*_drive_*_sync/oxts")):
        drive_dir = oxts.parent
        date = drive_dir.parent.name
        prefix = f"{date}_drive_"
        if oxts.is_dir() and drive_dir.name.startswith(prefix):
            out.append(f"{date}/{drive_dir.name[len(prefix):-len('_sync')]}")
    return out


def list_odometry_sequences(root: Path) -> list[str]:
    """Every KITTI odometry sequence under ``root`` with stereo images (sorted names)."""
    base = odometry_base(root)
    return sorted(d.name for d in (base / "sequences").glob("*")
                  if (d / "image_0").is_dir() and (d / "image_1").is_dir())

