"""What a failed job leaves: a one-line reason, a ``failed.json`` marker, or no folder at all.

A job that fails before any step ran leaves no run folder (Hydra has already made one, with
its ``.hydra/`` and the ``odofuse.log`` handler: :func:`remove_leftovers` takes them away).
A job that fails later, or any failed job of a sweep, keeps its folder and gets
``failed.json`` (:func:`mark_failed`): the sweep summary lists it with its reason, and
``mode=report`` skips it (it has no ``config.yaml``/``steps.json``/``metrics.json``).
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any

__all__ = ["FAILED_FILE", "one_line", "mark_failed", "read_failure", "clear_failure",
           "remove_leftovers", "hydra_error_line"]

FAILED_FILE = "failed.json"
_HYDRA_FILES = {".hydra": {"config.yaml", "hydra.yaml", "overrides.yaml"}}
_HYDRA_MADE = ("odofuse.log", "multirun.yaml")  # a job's log, a sweep's config


def one_line(exc: BaseException | str) -> str:
    """The message of ``exc`` on one line (line breaks become ``"; "``)."""
    text = str(exc) if not isinstance(exc, str) else exc
    parts = [s.strip() for s in text.splitlines() if s.strip()]
    return "; ".join(parts) if parts else type(exc).__name__


def mark_failed(run_dir: Path, message: str, kind: str, exit_code: int) -> Path:
    """Write ``run_dir/failed.json`` atomically.

    Parameters
    ----------
    message : the one-line reason (what the job printed on stderr).
    kind : ``"input"`` (an input error, exit 2), ``"error"`` (an unexpected exception,
        exit 1) or ``"interrupted"`` (Ctrl-C, exit 130).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    doc = {"status": "failed", "kind": kind, "exit_code": int(exit_code),
           "error": one_line(message)}
    tmp = run_dir / f".{FAILED_FILE}-{uuid.uuid4().hex[:8]}"
    tmp.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    target = run_dir / FAILED_FILE
    os.replace(tmp, target)
    return target


def read_failure(run_dir: Path) -> dict[str, Any] | None:
    """The ``failed.json`` of ``run_dir`` (``error`` always set), or None when it has none."""
    path = Path(run_dir) / FAILED_FILE
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        doc = {}
    if not isinstance(doc, dict):
        doc = {}
    doc.setdefault("status", "failed")
    doc.setdefault("kind", "error")
    doc["error"] = one_line(str(doc.get("error") or f"unreadable {path}"))
    return doc


def clear_failure(run_dir: Path) -> None:
    """Remove a stale ``failed.json`` (a later run of the same folder succeeded)."""
    try:
        (Path(run_dir) / FAILED_FILE).unlink()
    except FileNotFoundError:
        pass


def remove_leftovers(run_dir: Path) -> bool:
    """Remove ``run_dir`` when it holds nothing but what Hydra made for the job
    (``.hydra/``, ``odofuse.log``; a sweep's ``multirun.yaml``), then its parent when that
    is left empty (the date folder of ``outputs/runs/<date>/<time>``). A folder holding
    anything else is left alone.

    Returns
    -------
    Whether ``run_dir`` was removed.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return False
    for entry in run_dir.iterdir():
        if entry.name in _HYDRA_MADE and entry.is_file():
            continue
        allowed = _HYDRA_FILES.get(entry.name)
        if allowed is None or not entry.is_dir():
            return False
        if any(p.name not in allowed or not p.is_file() for p in entry.iterdir()):
            return False
    shutil.rmtree(run_dir, ignore_errors=True)
    try:
        run_dir.parent.rmdir()  # only when empty
    except OSError:
        pass
    return not run_dir.exists()


def hydra_error_line(exc: BaseException) -> str:
    """Hydra's or OmegaConf's multi-line report of a bad override or config on one line.

    Drops the object/reference type lines and the config search path, keeps the key
    (``full_key``) when the message does not name it, and lists options on one line:
    ``In 'config': Could not find 'sensors/lidar'; Available options in 'sensors': gps, imu``.
    """
    texts = [str(exc)]
    cause = exc.__cause__ or exc.__context__
    if cause is not None and str(cause) and str(cause) not in texts[0]:
        texts.append(str(cause))
    segments: list[str] = []
    items: list[str] | None = None
    keys: list[str] = []
    for text in texts:
        for raw in text.splitlines():
            line = raw.strip()
            if not line:
                continue
            if line.startswith("Config search path"):
                break
            if line.startswith(("object_type=", "reference_type=")):
                continue
            if line.startswith("full_key:"):
                keys.append(line.partition(":")[2].strip())
                continue
            if raw[:1] in (" ", "\t") and items is not None:
                items.append(line)
                continue
            if items is not None:
                segments[-1] += " " + ", ".join(items)
                items = None
            segments.append(line)
            if line.endswith(":"):
                items = []
    if items is not None and segments:
        segments[-1] += " " + ", ".join(items)
    message = "; ".join(s.rstrip(".") if s.endswith(".") else s for s in segments)
    for key in dict.fromkeys(keys):
        if key and key not in message:
            message += f" (key {key})"
    return message or type(exc).__name__
