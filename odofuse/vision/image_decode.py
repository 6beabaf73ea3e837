"""Decode image messages (raw pixel buffers, compressed PNG/JPEG bytes) to 8-bit grayscale.

The ROS bag reader (``odofuse.io.rosbag_read``) hands the pixels of ``sensor_msgs/Image``
and the bytes of ``sensor_msgs/CompressedImage`` here; OpenCV stays in ``vision/``.
"""

from __future__ import annotations

import cv2
import numpy as np

from odofuse.errors import DataFormatError

__all__ = ["gray_from_raw", "gray_from_compressed", "RAW_ENCODINGS"]

RAW_ENCODINGS = ("mono8", "bgr8", "rgb8")
"""The ``sensor_msgs/Image`` encodings odofuse reads."""


def gray_from_raw(data: np.ndarray, height: int, width: int, step: int, encoding: str,
                  where: str) -> np.ndarray:
    """(H, W) uint8 grayscale of a raw image buffer.

    Parameters
    ----------
    data : the message's bytes (uint8). height, width, step : its size and row stride (bytes).
    encoding : ``mono8``, ``bgr8`` or ``rgb8``. where : what to name in an error.

    Raises
    ------
    DataFormatError
        For another encoding or a buffer shorter than ``height * step``.
    """
    if encoding not in RAW_ENCODINGS:
        raise DataFormatError(f"image encoding {encoding!r} not supported (use one of "
                              f"{', '.join(RAW_ENCODINGS)} or a CompressedImage)", where)
    channels = 1 if encoding == "mono8" else 3
    buf = np.frombuffer(np.asarray(data, dtype=np.uint8).tobytes(), dtype=np.uint8)
    if height <= 0 or width <= 0 or step < width * channels or buf.size < height * step:
        raise DataFormatError(f"image buffer of {buf.size} bytes does not hold {height} rows "
                              f"of step {step} for {width} px {encoding}", where)
    rows = buf[:height * step].reshape(height, step)[:, :width * channels]
    if channels == 1:
        return np.ascontiguousarray(rows)
    img = rows.reshape(height, width, 3)
    code = cv2.COLOR_BGR2GRAY if encoding == "bgr8" else cv2.COLOR_RGB2GRAY
    return cv2.cvtColor(np.ascontiguousarray(img), code)


def gray_from_compressed(data: np.ndarray, where: str) -> np.ndarray:
    """(H, W) uint8 grayscale of PNG or JPEG bytes (``sensor_msgs/CompressedImage``)."""
    buf = np.frombuffer(np.asarray(data, dtype=np.uint8).tobytes(), dtype=np.uint8)
    img = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE) if buf.size else None
    if img is None or img.ndim != 2 or img.size == 0:
        raise DataFormatError("compressed image cannot be decoded", where)
    return img
