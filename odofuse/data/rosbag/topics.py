"""Which of the configured topics a bag has: the topic keys, kitti2bag's names, and the
:class:`~odofuse.data.loaders.DatasetContents` of a bag from its topic list."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from odofuse.errors import ConfigError
from odofuse.io import rosbag_read as rb

__all__ = ["TOPIC_KEYS", "KITTI2BAG_TOPICS", "bag_contents", "present_topics",
           "rosbag_contents"]

TOPIC_KEYS = ("left", "right", "left_info", "right_info", "imu", "gnss", "speed", "truth")
KITTI2BAG_TOPICS = {
    "left": "/kitti/camera_gray_left/image_raw",
    "right": "/kitti/camera_gray_right/image_raw",
    "left_info": "/kitti/camera_gray_left/camera_info",
    "right_info": "/kitti/camera_gray_right/camera_info",
    "imu": "/kitti/oxts/imu",
    "gnss": "/kitti/oxts/gps/fix",
    "speed": "/kitti/oxts/gps/vel",
    "truth": "/kitti/oxts/pose",
}
"""kitti2bag's topic names (``truth``: the OXTS pose, which odofuse's writer adds)."""


def present_topics(topics: Mapping[str, Any], avail: Mapping[str, str]) -> dict[str, str]:
    """``{key: topic}`` of the configured topics (:data:`TOPIC_KEYS`) found in ``avail``."""
    return {k: str(topics[k]) for k in TOPIC_KEYS if topics.get(k) and str(topics[k]) in avail}


def bag_contents(path: Path, topics: Mapping[str, Any]) -> tuple[dict[str, str], dict[str, str]]:
    """``(present, bag topics)``: the configured topics found in the bag
    (``{key: topic}``) and every topic of the bag with its type."""
    with rb.open_bag(path) as reader:
        avail = rb.bag_topics(reader)
    return present_topics(topics, avail), avail


def rosbag_contents(path: Path, topics: Mapping[str, Any]) -> Any:
    """:class:`~odofuse.data.loaders.DatasetContents` of a bag from its topic list (no
    message is read); ``missing`` names each absent topic and lists the bag's topics."""
    from odofuse.data.loaders import DatasetContents

    if not Path(path).exists():
        from odofuse.io.listing import nearest_listing

        near = nearest_listing(Path(path))
        raise ConfigError(f"dataset.path: {path} does not exist" + (f" ({near})" if near else ""))
    present, avail = bag_contents(path, topics)
    listing = ", ".join(f"{t} ({typ})" for t, typ in sorted(avail.items())) or "none"

    def why(*keys: str) -> str:
        gone = [k for k in keys if k not in present]
        return "; ".join(f"dataset.topics.{k}={topics.get(k)} is not in the bag" for k in gone) \
            + f" (the bag's topics: {listing})"

    missing = {}
    images = "left" in present and "right" in present
    if not images:
        missing["images"] = why("left", "right")
    imu_gps = "imu" in present and "gnss" in present
    if not imu_gps:
        missing["imu_gps"] = why("imu", "gnss")
    if "truth" not in present:
        missing["ground_truth"] = why("truth")
    if "speed" not in present:
        missing["speed"] = why("speed")
    return DatasetContents(images, imu_gps, "truth" in present, missing,
                           speed="speed" in present)
