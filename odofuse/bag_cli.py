"""``odofuse-kitti2bag ROOT DATE DRIVE OUT``: write a KITTI raw drive as a ROS bag.

The bag has kitti2bag's topics and frames (:mod:`odofuse.io.rosbag_write`), so
``dataset=rosbag dataset.path=OUT`` reads it with the default topics. ``--storage``
chooses a ROS 1 ``.bag`` file (default) or a ROS 2 bag folder (``sqlite3``, ``mcap``).
Input errors: one line, exit 2; a failed write leaves nothing at ``OUT``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    from odofuse.io.rosbag_write import STORAGES

    p = argparse.ArgumentParser(
        prog="odofuse-kitti2bag",
        description="Write a KITTI raw synced drive (ROOT/DATE/DATE_drive_DRIVE_sync) as a "
                    "ROS bag in kitti2bag's layout, with rosbags (no ROS install).")
    p.add_argument("root", type=Path, help="the raw root (holding DATE/ folders)")
    p.add_argument("date", help="e.g. 2011_09_30")
    p.add_argument("drive", help="e.g. 0020")
    p.add_argument("out", type=Path, help="the bag to write (must not exist)")
    p.add_argument("--storage", choices=STORAGES, default="rosbag1",
                   help="rosbag1 (a .bag file, default), sqlite3 or mcap (a ROS 2 folder)")
    p.add_argument("--no-images", action="store_true",
                   help="leave out the stereo images, camera info and /tf_static")
    return p


def main(argv: list[str] | None = None) -> int:
    from odofuse.errors import OdofuseError
    from odofuse.io.rosbag_write import write_kitti_raw_bag

    args = _parser().parse_args(argv)
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        out = write_kitti_raw_bag(args.root, args.date, args.drive, args.out, args.storage,
                                  images=not args.no_images)
    except (OdofuseError, OSError) as exc:
        print(f"odofuse-kitti2bag: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("odofuse-kitti2bag: interrupted", file=sys.stderr)
        return 130
    print(f"odofuse-kitti2bag: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
