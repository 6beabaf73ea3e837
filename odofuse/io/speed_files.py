"""Vehicle-speed records in a drive folder: ``speed/speed.txt``.

One line per sample, ``t_ns speed_mps``: the timestamp in integer nanoseconds since the
Unix epoch (the clock of the drive's ``timestamps.txt``) and the forward speed (m/s,
negative when reversing). Lines starting with ``#`` are comments.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from odofuse.errors import DataFormatError

__all__ = ["SPEED_FILE", "write_speed", "read_speed"]

SPEED_FILE = Path("speed") / "speed.txt"
"""The speed records of a drive, relative to its ``<date>_drive_<drive>_sync`` folder."""


def write_speed(path: Path, t_ns: np.ndarray, speed_mps: np.ndarray) -> None:
    """Write (N,) int64 ns timestamps and (N,) speeds (m/s) to ``path`` (folders made)."""
    t = np.asarray(t_ns, np.int64)
    v = np.asarray(speed_mps, float)
    if t.shape != v.shape or t.ndim != 1:
        raise ValueError(f"write_speed: shapes {t.shape} and {v.shape} differ or are not 1-D")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# t_ns speed_mps"] + [f"{int(a)} {b:.6f}" for a, b in zip(t, v)]
    path.write_text("\n".join(lines) + "\n")


def read_speed(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(t_ns, speed_mps)`` of ``path``: (N,) int64 strictly increasing and (N,) finite.

    Raises
    ------
    DataFormatError
        Naming the file and line of a malformed, non-finite or out-of-order record, or an
        unreadable or empty file.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"cannot read speed records: {exc}", path) from exc
    t: list[int] = []
    v: list[float] = []
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.split()
        if len(parts) != 2:
            raise DataFormatError(f"expected 't_ns speed_mps', got {s!r}", path, i)
        try:
            ti, vi = int(parts[0]), float(parts[1])
        except ValueError as exc:
            raise DataFormatError(f"bad speed record {s!r}: {exc}", path, i) from exc
        if not np.isfinite(vi):
            raise DataFormatError(f"non-finite speed {parts[1]!r}", path, i)
        if t and ti <= t[-1]:
            raise DataFormatError(f"timestamp {ti} not after the previous one ({t[-1]})",
                                  path, i)
        t.append(ti)
        v.append(vi)
    if not t:
        raise DataFormatError("no speed records", path)
    return np.array(t, np.int64), np.array(v, float)
