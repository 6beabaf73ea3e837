"""``odofuse mode=cache``: the step cache's size per step, and pruning by size or age.

Entries are ``<cache>/<step>/<key[:2]>/<key>/`` (:class:`odofuse.pipeline.cache.Cache`) and
the generated synthetic drives ``<cache>/synthetic/<key>/``. Reading an entry sets its
folder's mtime, so "last used" is that mtime. Pruning removes the least recently used
entries first: every entry unused for ``cache.prune_days`` days, then more until the cache
holds at most ``cache.prune_gb`` GB. An entry whose ``.lock-<key>`` a running job holds (one
computing it, or reading a synthetic drive's images) is skipped: the pruner deletes an entry
only while holding that lock exclusively itself (:func:`odofuse.io.locks.try_exclusive`).
Folders left by interrupted writers (``.tmp-*``, ``.trash-*``) go too, once a day old.
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import time
import uuid
from collections.abc import Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from odofuse.errors import ConfigError
from odofuse.io.locks import try_exclusive

__all__ = ["CacheEntry", "scan_cache", "prune_cache", "cache_table", "cache_command"]

log = logging.getLogger("odofuse")
SYNTHETIC = "synthetic"
LEFTOVER_AGE_S = 86400.0
"""A ``.tmp-*``/``.trash-*`` folder this old has no live writer (entries take minutes)."""
_GB = 1e9


@dataclass(frozen=True)
class CacheEntry:
    """One cache entry (or leftover folder) on disk."""

    step: str
    path: Path
    lock: Path
    size_bytes: int
    last_used_unix_s: float


def _size_bytes(folder: Path) -> int:
    total = 0
    for base, _, files in os.walk(folder):
        for name in files:
            try:
                total += os.lstat(os.path.join(base, name)).st_size
            except OSError:
                pass
    return total


def _entry(step: str, path: Path, lock: Path) -> CacheEntry | None:
    try:
        mtime = path.stat().st_mtime
    except OSError:  # removed meanwhile
        return None
    return CacheEntry(step, path, lock, _size_bytes(path), mtime)


def _leftover_lock(path: Path) -> Path | None:
    """The lock of the entry a ``.tmp-<key>-...`` folder is being written for."""
    if path.name.startswith(".tmp-"):
        key = path.name[len(".tmp-"):].split("-", 1)[0]
        return path.parent / f".lock-{key}"
    return None


def scan_cache(root: Path) -> tuple[list[CacheEntry], list[CacheEntry]]:
    """``(entries, leftovers)`` under the cache folder ``root`` (both empty if it is absent).

    Leftovers are the temporary folders of writers (``.tmp-*``, a synthetic drive's
    ``.<key>.*``) and discarded entries (``.trash-*``); their ``lock`` is the entry's lock
    where one applies, else the folder itself (never held).
    """
    root = Path(root)
    entries: list[CacheEntry] = []
    leftovers: list[CacheEntry] = []
    if not root.is_dir():
        return entries, leftovers
    for step_dir in sorted(p for p in root.iterdir() if p.is_dir() and p.name[0] != "."):
        step = step_dir.name
        if step == SYNTHETIC:
            for d in sorted(p for p in step_dir.iterdir() if p.is_dir()):
                if d.name.startswith("."):
                    item = _entry(step, d, d)
                    if item is not None:
                        leftovers.append(item)
                elif (item := _entry(step, d, step_dir / f".lock-{d.name}")) is not None:
                    entries.append(item)
            continue
        for shard in sorted(p for p in step_dir.iterdir() if p.is_dir() and p.name[0] != "."):
            for d in sorted(p for p in shard.iterdir() if p.is_dir()):
                if d.name.startswith((".tmp-", ".trash-")):
                    item = _entry(step, d, _leftover_lock(d) or d)
                    if item is not None:
                        leftovers.append(item)
                elif not d.name.startswith("."):
                    item = _entry(step, d, shard / f".lock-{d.name}")
                    if item is not None:
                        entries.append(item)
    return entries, leftovers


@dataclass(frozen=True)
class PruneResult:
    """What :func:`prune_cache` removed (or would remove, in a dry run) and kept as held."""

    removed: tuple[CacheEntry, ...]
    held: tuple[CacheEntry, ...]
    leftovers_removed: tuple[CacheEntry, ...]


def _remove(entry: CacheEntry) -> None:
    """Delete an entry (renamed away first, so no reader sees half of it) and its lock
    file; the caller holds the lock."""
    trash = entry.path.with_name(f".trash-{entry.path.name}-{uuid.uuid4().hex[:8]}")
    try:
        os.rename(entry.path, trash)
    except OSError:
        return
    shutil.rmtree(trash, ignore_errors=True)
    if entry.lock != entry.path:
        try:
            entry.lock.unlink()
        except OSError:
            pass


def prune_cache(root: Path, max_gb: float | None = None, max_age_days: float | None = None,
                dry_run: bool = False, now_unix_s: float | None = None) -> PruneResult:
    """Remove the least recently used entries of the cache ``root``.

    Parameters
    ----------
    max_gb : keep at most this many GB of entries (None: no size limit).
    max_age_days : remove every entry last used more than this many days ago (None: none).
    dry_run : report what would go, remove nothing.
    now_unix_s : the present (default: the clock), for tests.

    Returns
    -------
    :class:`PruneResult`; an entry a running job holds is in ``held``, never removed.
    """
    for name, value in (("cache.prune_gb", max_gb), ("cache.prune_days", max_age_days)):
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"{name}: must be a number >= 0, got {value}")
    now = time.time() if now_unix_s is None else float(now_unix_s)
    entries, leftovers = scan_cache(root)
    total = sum(e.size_bytes for e in entries)
    removed: list[CacheEntry] = []
    held: list[CacheEntry] = []
    for entry in sorted(entries, key=lambda e: e.last_used_unix_s):
        too_old = max_age_days is not None and now - entry.last_used_unix_s > max_age_days * 86400
        too_big = max_gb is not None and total > max_gb * _GB
        if not (too_old or too_big):
            continue
        with try_exclusive(entry.lock) as mine:
            if not mine:
                held.append(entry)
                continue
            if not dry_run:
                _remove(entry)
        total -= entry.size_bytes
        removed.append(entry)
    gone: list[CacheEntry] = []
    for left in leftovers:
        if now - left.last_used_unix_s <= LEFTOVER_AGE_S:
            continue
        lock = try_exclusive(left.lock) if left.lock != left.path else nullcontext(True)
        with lock as mine:
            if mine:
                if not dry_run:
                    shutil.rmtree(left.path, ignore_errors=True)
                gone.append(left)
    return PruneResult(tuple(removed), tuple(held), tuple(gone))


def cache_table(entries: Sequence[CacheEntry]) -> list[list[str]]:
    """Rows ``[step, entries, size, last used]`` per step (largest first), then the total."""
    by_step: dict[str, list[CacheEntry]] = {}
    for e in entries:
        by_step.setdefault(e.step, []).append(e)

    def row(name: str, items: Sequence[CacheEntry]) -> list[str]:
        used = [e.last_used_unix_s for e in items]
        span = (f"{_day(min(used))} .. {_day(max(used))}" if used and _day(min(used)) !=
                _day(max(used)) else (_day(used[0]) if used else "-"))
        return [name, str(len(items)), _mb(items), span]

    rows = [row(step, items) for step, items in
            sorted(by_step.items(), key=lambda kv: -sum(e.size_bytes for e in kv[1]))]
    rows.append(row("total", list(entries)))
    return rows


def _day(unix_s: float) -> str:
    return time.strftime("%Y-%m-%d", time.localtime(unix_s))


def _human(n_bytes: float) -> str:
    """``"512 B"``, ``"12.3 kB"``, ``"170.2 MB"``, ``"1.20 GB"`` (powers of 1000)."""
    if n_bytes < 1e3:
        return f"{n_bytes:.0f} B"
    if n_bytes < 1e6:
        return f"{n_bytes / 1e3:.1f} kB"
    if n_bytes < 1e9:
        return f"{n_bytes / 1e6:.1f} MB"
    return f"{n_bytes / 1e9:.2f} GB"


def _mb(items: Sequence[CacheEntry]) -> str:
    return _human(sum(e.size_bytes for e in items))


def cache_command(plain: Mapping[str, Any]) -> PruneResult | None:
    """``odofuse mode=cache``: print the cache's size per step on stdout and, with
    ``cache.prune_gb`` or ``cache.prune_days``, prune it first (``cache.dry_run=true``:
    say what would go)."""
    from odofuse.report._render import Table

    root = Path(plain["paths"]["cache_dir"])
    opts = plain.get("cache") or {}
    max_gb, max_days = opts.get("prune_gb"), opts.get("prune_days")
    dry = bool(opts.get("dry_run", False))
    result = None
    if max_gb is not None or max_days is not None:
        result = prune_cache(root, max_gb=None if max_gb is None else float(max_gb),
                             max_age_days=None if max_days is None else float(max_days),
                             dry_run=dry)
        verb = "would remove" if dry else "removed"
        print(f"{verb} {len(result.removed)} entries ({_mb(result.removed)}), least recently "
              "used first" + (f", and {len(result.leftovers_removed)} leftover folders of "
                              f"interrupted writers ({_mb(result.leftovers_removed)})"
                              if result.leftovers_removed else ""))
        if result.held:
            print(f"kept {len(result.held)} entries ({_mb(result.held)}) a running job holds")
        print()
    entries, leftovers = scan_cache(root)
    if not entries and not leftovers:
        print(f"cache {root}: empty" + ("" if root.is_dir() else " (no such folder)"))
        return result
    print(Table(f"cache {root}", ["step", "entries", "size", "last used"],
                cache_table(entries)).to_markdown())
    if leftovers:
        print(f"{len(leftovers)} folders of interrupted or concurrent writers "
              f"(.tmp-*, .trash-*): {_mb(leftovers)}; pruning removes those a day old")
    return result
