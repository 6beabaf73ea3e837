"""Advisory file locks (``fcntl.flock``) on the ``.lock-<key>`` files beside cache entries.

A job computing an entry holds its lock exclusively (``Cache.computing``); a job reading
files of an entry for as long as it runs (the images of a synthetic drive) holds it shared
(:func:`hold_shared`, until :func:`release_held`); the cache pruner deletes an entry only
while it holds the lock exclusively itself (:func:`try_exclusive`), so it never removes one
a running job holds. Without ``fcntl`` (not POSIX) every call succeeds without locking.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO

__all__ = ["exclusive", "hold_shared", "release_held", "try_exclusive"]

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

_HELD: dict[Path, IO[bytes]] = {}


def _open_locked(path: Path, mode: int) -> IO[bytes] | None:
    """``path`` opened (created if needed) and locked with ``mode``; None when ``LOCK_NB``
    is in ``mode`` and another process holds an incompatible lock. The lock is taken on
    the file that is at ``path`` once locked (a pruner may have replaced it meanwhile)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fh = open(path, "a+b")  # noqa: SIM115 - the caller owns the handle
        try:
            fcntl.flock(fh.fileno(), mode)
        except BlockingIOError:
            fh.close()
            return None
        except BaseException:
            fh.close()
            raise
        try:
            same = os.fstat(fh.fileno()).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fh
        fh.close()  # the file was unlinked while we waited: lock the new one


def hold_shared(path: Path) -> None:
    """Hold a shared lock on ``path`` until :func:`release_held` (or the process ends);
    waits while another process holds it exclusively. Holding it twice is a no-op."""
    path = Path(path)
    if fcntl is None or path in _HELD:
        return
    try:
        fh = _open_locked(path, fcntl.LOCK_SH)
    except OSError:  # a read-only cache: nobody can prune it either
        return
    if fh is not None:
        _HELD[path] = fh


def release_held() -> None:
    """Release every lock :func:`hold_shared` took in this process."""
    while _HELD:
        _, fh = _HELD.popitem()
        fh.close()


@contextlib.contextmanager
def exclusive(path: Path) -> Iterator[None]:
    """Hold ``path`` exclusively for the block, waiting while another process holds it."""
    if fcntl is None:  # pragma: no cover - not POSIX
        yield
        return
    fh = _open_locked(Path(path), fcntl.LOCK_EX)
    try:
        yield
    finally:
        if fh is not None:
            fh.close()


@contextlib.contextmanager
def try_exclusive(path: Path) -> Iterator[bool]:
    """Hold ``path`` exclusively without waiting: yields True when locked (until the block
    ends), False when another process holds it (shared or exclusive). A lock this process
    holds through :func:`hold_shared` counts as held."""
    path = Path(path)
    if path in _HELD:
        yield False
        return
    if fcntl is None:  # pragma: no cover - not POSIX
        yield True
        return
    fh = _open_locked(path, fcntl.LOCK_EX | fcntl.LOCK_NB)
    if fh is None:
        yield False
        return
    try:
        yield True
    finally:
        fh.close()
