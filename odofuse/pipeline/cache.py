"""Content-addressed step cache (redun-style key chain, DVC-style atomic entries).

A key is the sha256 of canonical JSON over the step name, its declared version, the
fingerprint of the code it runs and of the numeric libraries that code uses
(:mod:`odofuse.pipeline.codehash`), its resolved config subtree, the keys of its inputs and
the fingerprint of the raw data it reads. An entry lives at
``<root>/<step>/<key[:2]>/<key>/`` and holds the artefact files and ``manifest.json`` (what
made it, and the sha256 of every file). Entries are written into a temporary sibling folder
and renamed into place, so a reader never sees half an entry, a killed run leaves only an
ignored ``.tmp-*`` folder, and two processes racing to write the same entry both end with
one complete copy. An entry whose files no longer match their checksums is treated as absent
(and removed), never read. Reading an entry marks it used (the folder's mtime):
``odofuse mode=cache`` (:mod:`odofuse.pipeline.cache_admin`) prunes the least recently used
first, and never an entry whose ``.lock-<key>`` a running job holds.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import shutil
import time
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from odofuse.errors import CacheError
from odofuse.io.artefacts import load_artefact, save_artefact
from odofuse.io.locks import exclusive

__all__ = ["canonical_json", "step_key", "Cache", "file_sha256"]

log = logging.getLogger(__name__)
MANIFEST = "manifest.json"


def _refuse(obj: Any) -> Any:
    raise CacheError(f"a cache key cannot hold a {type(obj).__module__}.{type(obj).__name__} "
                     f"({obj!r:.80}): keys are made of JSON values (str, numbers, bool, None, "
                     "lists, dicts) only")


def canonical_json(obj: Any) -> str:
    """Canonical JSON (sorted keys, no spaces, finite numbers only) used for keys.

    Raises
    ------
    CacheError
        For a value JSON cannot hold (an object, a set, NaN): an unknown object's ``str()``
        may hide what distinguishes two values, so it never stands in for it.
    """
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False,
                          default=_refuse)
    except ValueError as exc:
        raise CacheError(f"a cache key cannot hold {exc}") from exc


def step_key(
    step: str,
    version: int | str,
    config: Mapping[str, Any],
    input_keys: Mapping[str, str],
    data_fingerprint: str,
    code_fingerprint: str = "",
) -> str:
    """sha256 hex key of one step execution (see module docstring)."""
    payload = {
        "step": step,
        "version": version,
        "code": code_fingerprint,
        "config": config,
        "inputs": dict(input_keys),
        "data": data_fingerprint,
    }
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass(frozen=True)
class Cache:
    """A cache folder. ``root`` is shared by every run and sweep job that uses it."""

    root: Path

    def entry_dir(self, step: str, key: str) -> Path:
        return self.root / step / key[:2] / key

    @contextlib.contextmanager
    def computing(self, step: str, key: str) -> Iterator[None]:
        """Hold the entry's lock while it is computed: a concurrent job (another sweep job,
        on this machine or on a node sharing the folder) that wants the same entry waits,
        then finds it in the cache instead of computing it again (``fcntl.flock``; without
        it, concurrent writers are still safe, only duplicated)."""
        with exclusive(self.lock_path(step, key)):
            yield

    def lock_path(self, step: str, key: str) -> Path:
        """The entry's lock file, ``<root>/<step>/<key[:2]>/.lock-<key>``."""
        return self.root / step / key[:2] / f".lock-{key}"

    def has(self, step: str, key: str) -> bool:
        return self._verified(self.entry_dir(step, key)) is not None

    def _verified(self, entry: Path) -> dict[str, Any] | None:
        """The manifest of a complete, untampered entry, else None (bad entries are removed)."""
        manifest_path = entry / MANIFEST
        if not manifest_path.is_file():
            return None
        try:
            manifest = json.loads(manifest_path.read_text())
            files = manifest["files"]
            ok = all(file_sha256(entry / name) == digest for name, digest in files.items())
        except (OSError, ValueError, KeyError, TypeError):
            ok = False
        if ok:
            try:
                os.utime(entry)  # last used now: the pruner removes the least recently used
            except OSError:
                pass  # a read-only cache
            return manifest
        log.warning("cache entry %s fails its checksums: discarding it and recomputing", entry)
        self._discard(entry)
        return None

    def _discard(self, entry: Path) -> None:
        trash = entry.with_name(f".trash-{entry.name}-{uuid.uuid4().hex[:8]}")
        try:
            os.rename(entry, trash)
        except OSError:
            return
        shutil.rmtree(trash, ignore_errors=True)

    def load(self, step: str, key: str) -> tuple[Any, dict[str, Any]] | None:
        """``(artefact, manifest)`` of a verified entry, or None when absent or corrupt."""
        entry = self.entry_dir(step, key)
        manifest = self._verified(entry)
        if manifest is None:
            return None
        try:
            return load_artefact(entry), manifest
        except (CacheError, TypeError, ValueError, OSError) as exc:
            # OSError: the entry was pruned between its check and its read
            log.warning("cache entry %s cannot be decoded (%s): recomputing", entry, exc)
            self._discard(entry)
            return None

    def store(
        self, step: str, key: str, artefact: Any, meta: Mapping[str, Any], compress: bool = False
    ) -> dict[str, Any]:
        """Write an entry atomically; returns its manifest. Safe against concurrent writers."""
        final = self.entry_dir(step, key)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = final.parent / f".tmp-{key}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir()
        try:
            files = save_artefact(tmp, artefact, compress=compress)
            manifest = {
                "step": step,
                "key": key,
                "created_unix_s": time.time(),
                "files": {p.name: file_sha256(p) for p in files},
                **meta,
            }
            (tmp / MANIFEST).write_text(json.dumps(manifest, sort_keys=True, indent=1, default=str))
            for p in tmp.iterdir():
                with open(p, "rb") as fh:
                    os.fsync(fh.fileno())
            try:
                os.rename(tmp, final)
            except OSError:
                if self._verified(final) is not None:  # another writer won the race
                    shutil.rmtree(tmp, ignore_errors=True)
                else:  # a corrupt entry was in the way and has just been discarded
                    os.rename(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return manifest
