"""Image messages (``sensor_msgs/Image`` mono8, bgr8, rgb8, and ``CompressedImage``): the
index of a topic's images and :class:`BagImageReader`, which reads one when asked."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from odofuse.errors import DataFormatError
from odofuse.io.rosbag_read.bags import increasing, messages, open_bag, stamp_ns

__all__ = ["IMAGE_TYPES", "BagImageReader", "read_image_index"]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")


def read_image_index(reader: Any, topic: str, where: Path, on_bad: str = "error"
                     ) -> tuple[np.ndarray, np.ndarray, str, tuple[int, int]]:
    """``(header t_ns (N,), record t_ns (N,), frame_id, (width, height))`` of the image
    messages on ``topic`` in header-stamp order (the pixels are not kept)."""
    from odofuse.vision.image_decode import gray_from_compressed

    stamps, records, frame, size = [], [], "", (0, 0)
    for t_rec, typ, m in messages(reader, topic, IMAGE_TYPES, where):
        stamps.append(stamp_ns(m))
        records.append(t_rec)
        if not frame:
            frame = str(m.header.frame_id).lstrip("/")
            if typ == "sensor_msgs/msg/Image":
                size = (int(m.width), int(m.height))
            else:
                img = gray_from_compressed(m.data, f"{where} {topic}")
                size = (img.shape[1], img.shape[0])
    if not stamps:
        raise DataFormatError(f"topic {topic}: no images", where)
    t = np.array(stamps, dtype=np.int64)
    order = increasing(t, topic, where, on_bad)
    return t[order], np.array(records, dtype=np.int64)[order], frame, size


class BagImageReader:
    """``path -> (H, W) uint8`` for :class:`odofuse.data.sequence.StereoFrames`.

    Each frame's "path" is a key ``<bag>/<topic>/<header stamp ns>`` that maps to the
    image message's topic and record time; the message is read from the bag when asked
    (one open reader per process, reopened after pickling), so memory does not grow
    with the drive's length.
    """

    def __init__(self, bag: Path, keys: dict[Path, tuple[str, int]],
                 rectify: Any = None, cams: dict[str, int] | None = None) -> None:
        self.bag = Path(bag)
        self.keys = keys
        self.rectify = rectify  # odofuse.vision.rectify.Rectification, or None
        self.cams = cams or {}  # topic -> camera index (0 left, 1 right) for rectify
        self._reader: Any = None
        self._ctx: Any = None

    def __getstate__(self) -> dict[str, Any]:
        return {"bag": self.bag, "keys": self.keys, "rectify": self.rectify, "cams": self.cams}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["bag"], state["keys"], state["rectify"],  # type: ignore[misc]
                      state["cams"])

    def _open(self) -> Any:
        if self._reader is None:
            self._ctx = open_bag(self.bag)
            self._reader = self._ctx.__enter__()
        return self._reader

    def __call__(self, path: Path) -> np.ndarray:
        from odofuse.vision.image_decode import gray_from_compressed, gray_from_raw

        if Path(path) not in self.keys:
            raise DataFormatError("no such image in the bag", path)
        topic, t_rec = self.keys[Path(path)]
        reader = self._open()
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=conns, start=t_rec, stop=t_rec + 1):
            msg = reader.deserialize(raw, conn.msgtype)
            if str(path).endswith(f"/{stamp_ns(msg)}"):
                if conn.msgtype == "sensor_msgs/msg/CompressedImage":
                    img = gray_from_compressed(msg.data, str(path))
                else:
                    img = gray_from_raw(msg.data, int(msg.height), int(msg.width),
                                        int(msg.step), str(msg.encoding), str(path))
                if self.rectify is not None:
                    img = self.rectify.apply(self.cams[topic], img)
                return img
        raise DataFormatError("image message not found in the bag", path)
