"""Bag access: find, fingerprint and open a bag, iterate the decoded messages of a topic,
and put them in header-stamp order (with the ``dataset.on_bad_sample`` policy).

A bag is a ROS 1 ``.bag`` file or a ROS 2 bag folder (holding ``metadata.yaml`` and its
``.db3``/``.mcap`` files); a ``.db3``/``.mcap`` file given alone stands for its folder.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.errors import ConfigError, DataFormatError

_log = logging.getLogger("odofuse")

__all__ = ["BAD_SAMPLE_POLICIES", "bag_files", "bag_fingerprint", "bag_topics", "connections",
           "increasing", "messages", "open_bag", "stamp_ns", "xyz"]


def _bag_path(path: Path) -> Path:
    """The path ``AnyReader`` opens: a ``.bag`` file or a ROS 2 bag folder."""
    path = Path(path)
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        path = path.parent
    if path.is_file() and path.suffix == ".bag":
        return path
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise DataFormatError("not a ROS 2 bag folder (no metadata.yaml)", path)
        return path
    if not path.exists():
        raise DataFormatError("no such ROS bag (a ROS 1 .bag file or a ROS 2 bag folder)", path)
    raise DataFormatError("not a ROS bag: expected a .bag file (ROS 1) or a bag folder "
                          "with metadata.yaml (ROS 2)", path)


def bag_files(path: Path) -> list[Path]:
    """The files holding the bag's data: the ``.bag`` itself, or the ROS 2 folder's
    ``metadata.yaml`` and storage files (sorted)."""
    p = _bag_path(path)
    if p.is_file():
        return [p]
    return [p / "metadata.yaml"] + sorted(f for f in p.iterdir()
                                          if f.suffix in (".db3", ".mcap", ".zstd"))


def bag_fingerprint(path: Path) -> str:
    """sha256 over the names and content of :func:`bag_files` (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    for f in bag_files(path):
        h.update(f.name.encode() + b"\0")
        inner = hashlib.sha256()
        with f.open("rb") as fh:
            while block := fh.read(1 << 20):
                inner.update(block)
        h.update(inner.digest())
    return h.hexdigest()


@contextmanager
def open_bag(path: Path) -> Iterator[Any]:
    """An open ``rosbags.highlevel.AnyReader`` on the bag (types from the bag, else the
    ROS 1 Noetic / ROS 2 Humble typestore); a bag it cannot open is a DataFormatError."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    p = _bag_path(path)
    store = get_typestore(Stores.ROS1_NOETIC if p.suffix == ".bag" else Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([p], default_typestore=store)
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as exc:
        raise DataFormatError(f"cannot open the ROS bag: {exc}", p) from exc
    try:
        yield reader
    finally:
        reader.close()


def bag_topics(reader: Any) -> dict[str, str]:
    """``{topic: message type}`` of an open bag (ROS 2 type names, ``sensor_msgs/msg/Imu``)."""
    return {c.topic: c.msgtype for c in reader.connections}


def connections(reader: Any, topic: str, types: tuple[str, ...], where: Path) -> list[Any]:
    """The connections of ``topic``; a DataFormatError when the bag has none or one of
    another type than ``types``."""
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        raise DataFormatError(f"topic {topic} not in the bag; it has: "
                              + ", ".join(sorted(bag_topics(reader))), where)
    bad = sorted({c.msgtype for c in conns if c.msgtype not in types})
    if bad:
        raise DataFormatError(f"topic {topic} is {', '.join(bad)}, expected "
                              + " or ".join(types), where)
    return conns


def messages(reader: Any, topic: str, types: tuple[str, ...],
              where: Path) -> Iterator[tuple[int, str, Any]]:
    """``(record time ns, type, message)`` of every message on ``topic``, in record order."""
    conns = connections(reader, topic, types, where)
    for conn, t_rec, raw in reader.messages(connections=conns):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:  # a truncated or foreign record
            raise DataFormatError(f"topic {topic}: message at record time {t_rec} ns cannot "
                                  f"be decoded: {exc}", where) from exc
        yield t_rec, conn.msgtype, msg


def stamp_ns(msg: Any) -> int:
    """The message's header stamp (int ns)."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(getattr(stamp, "nanosec", 0))


def xyz(v: Any) -> list[float]:
    """``[x, y, z]`` of a ``Vector3`` or ``Point``."""
    return [float(v.x), float(v.y), float(v.z)]


BAD_SAMPLE_POLICIES = ("error", "skip")
"""Values of ``on_bad`` (config key ``dataset.on_bad_sample``)."""


def _check_policy(on_bad: str) -> None:
    if on_bad not in BAD_SAMPLE_POLICIES:
        raise ConfigError(f"dataset.on_bad_sample: {on_bad!r} is not 'error' or 'skip'")


def increasing(t_ns: np.ndarray, topic: str, where: Path, on_bad: str = "error",
                ok: np.ndarray | None = None) -> np.ndarray:
    """Indexes that sort the messages by header stamp.

    A repeated stamp, or a message whose ``ok`` entry is False (non-finite values), is a
    DataFormatError naming the topic with ``on_bad="error"``; with ``"skip"`` it is left
    out (the first of a repeated stamp kept) and counted in a warning."""
    _check_policy(on_bad)
    order = np.argsort(t_ns, kind="stable")
    if ok is not None and not np.all(ok):
        k = int(np.flatnonzero(~ok)[0])
        if on_bad == "error":
            raise DataFormatError(f"topic {topic}: non-finite values in message {k}", where)
        _log.warning("%s: topic %s: %d messages with non-finite values skipped "
                     "(dataset.on_bad_sample=skip)", where, topic, int((~ok).sum()))
        order = order[ok[order]]
    t = t_ns[order]
    rep = np.diff(t) <= 0
    if len(t) > 1 and np.any(rep):
        k = int(np.argmax(rep))
        if on_bad == "error":
            raise DataFormatError(f"topic {topic}: two messages share the header stamp "
                                  f"{t[k]} ns (dataset.on_bad_sample=skip keeps the first)",
                                  where)
        _log.warning("%s: topic %s: %d messages with a repeated header stamp skipped "
                     "(dataset.on_bad_sample=skip)", where, topic, int(rep.sum()))
        order = order[np.concatenate([[True], ~rep])]
    return order
