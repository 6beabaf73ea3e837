"""Calibration messages: the rectified projection of a ``CameraInfo`` and the static
transforms on ``/tf_static``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from odofuse.errors import DataFormatError
from odofuse.io.rosbag_read.bags import bag_topics, messages, xyz

__all__ = ["read_camera_info", "read_static_transforms"]


def _field(msg: Any, *names: str) -> Any:
    """The first of ``names`` the message has (ROS 1 ``P`` vs ROS 2 ``p``)."""
    for n in names:
        if hasattr(msg, n):
            return getattr(msg, n)
    raise AttributeError(names[0])


def read_camera_info(reader: Any, topic: str,
                     where: Path) -> tuple[np.ndarray, tuple[int, int], str]:
    """``(P (3, 4), (width, height), frame_id)`` of the first ``CameraInfo`` on ``topic``."""
    for _, _, m in messages(reader, topic, ("sensor_msgs/msg/CameraInfo",), where):
        P = np.asarray(_field(m, "p", "P"), dtype=float).reshape(3, 4)
        if not np.all(np.isfinite(P)) or P[0, 0] <= 0 or P[1, 1] <= 0:
            raise DataFormatError(f"topic {topic}: CameraInfo P is not a rectified "
                                  f"projection (fx, fy > 0): {P.tolist()}", where)
        return P, (int(m.width), int(m.height)), str(m.header.frame_id)
    raise DataFormatError(f"topic {topic}: no CameraInfo message", where)


def read_static_transforms(reader: Any, where: Path,
                           topic: str = "/tf_static") -> dict[tuple[str, str], np.ndarray]:
    """``{(parent, child): T_parent_child (4, 4)}`` of every transform on ``/tf_static``
    (empty when the bag has no such topic); a repeated pair keeps its first value."""
    from scipy.spatial.transform import Rotation

    if topic not in bag_topics(reader):
        return {}
    out: dict[tuple[str, str], np.ndarray] = {}
    for _, _, m in messages(reader, topic, ("tf2_msgs/msg/TFMessage",), where):
        for tf in m.transforms:
            key = (str(tf.header.frame_id).lstrip("/"), str(tf.child_frame_id).lstrip("/"))
            if key in out:
                continue
            r = tf.transform.rotation
            T = np.eye(4)
            T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
            T[:3, 3] = xyz(tf.transform.translation)
            out[key] = T
    return out
