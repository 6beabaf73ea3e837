"""Grayscale image files (the only place the data layer touches image codecs).

``read_gray`` is the ``reader`` of :class:`odofuse.data.sequence.StereoFrames`.
"""

from __future__ import annotations

import struct
from pathlib import Path

import cv2
import numpy as np

from odofuse.errors import DataFormatError

__all__ = ["read_gray", "write_gray_png", "png_size_px"]

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def read_gray(path: Path) -> np.ndarray:
    """Read an image file as 8-bit grayscale.

    Parameters
    ----------
    path : image file (PNG in KITTI).

    Returns
    -------
    (H, W) uint8 image.

    Raises
    ------
    DataFormatError
        When the file is missing, unreadable or cannot be decoded (names the file).
    """
    path = Path(path)
    if not path.is_file():
        raise DataFormatError("unreadable image (no such file)", path)
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None or img.ndim != 2 or img.size == 0:
        raise DataFormatError("unreadable image (cannot decode)", path)
    return img


def write_gray_png(path: Path, img: np.ndarray) -> None:
    """Write a (H, W) uint8 image as PNG, byte-identical for identical pixels.

    Parameters
    ----------
    path : target file; its folder must exist.
    img : (H, W) uint8 image.
    """
    img = np.asarray(img)
    if img.ndim != 2 or img.dtype != np.uint8:
        raise DataFormatError(f"write_gray_png needs (H, W) uint8, got {img.shape} {img.dtype}",
                              path)
    # zlib level 3 with run-length matching: on the noisy synthetic frames 2x faster than
    # the default strategy at level 3, and 13 % smaller (benchmarks/bench_synthetic.py)
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(img), [
        cv2.IMWRITE_PNG_COMPRESSION, 3, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE])
    if not ok:
        raise DataFormatError("cannot encode PNG", path)
    Path(path).write_bytes(buf.tobytes())


def png_size_px(path: Path) -> tuple[int, int]:
    """``(width, height)`` of a PNG from its header, without decoding the pixels."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            head = f.read(24)
    except OSError as exc:
        raise DataFormatError(f"unreadable image ({exc.strerror})", path) from exc
    if len(head) < 24 or head[:8] != _PNG_MAGIC or head[12:16] != b"IHDR":
        raise DataFormatError("unreadable image (not a PNG file)", path)
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)
