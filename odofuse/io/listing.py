"""What a folder holds, in a few words: the "found: ..." part of an error about a missing path."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

__all__ = ["found_in", "holds", "nearest_listing"]


def found_in(folder: Path, keep: Callable[[Path], bool] | None = None,
             name: Callable[[Path], str] | None = None, limit: int = 12) -> str:
    """``"found: a, b, c"`` (sorted names of ``folder``'s entries that ``keep`` accepts,
    hidden ones left out), ``"it holds nothing"`` or ``"no such folder"``.

    Parameters
    ----------
    keep : which entries count (default: every visible entry).
    name : how an entry is named in the list (default: its file name).
    limit : at most this many names; the rest are counted (``"... and 40 more"``).
    """
    folder = Path(folder)
    if not folder.is_dir():
        return "no such folder"
    try:
        entries = sorted(p for p in folder.iterdir() if not p.name.startswith("."))
    except OSError as exc:
        return f"unreadable ({exc.strerror})"
    names = [(name or (lambda p: p.name))(p) for p in entries if keep is None or keep(p)]
    if not names:
        return "it holds nothing" if keep is None else "none there"
    more = f" ... and {len(names) - limit} more" if len(names) > limit else ""
    return "found: " + ", ".join(names[:limit]) + more


def holds(folder: Path, limit: int = 12) -> str:
    """``"holds: a, b"``, ``"holds nothing"`` or ``"does not exist"``: what ``folder`` has,
    to follow its name in a message."""
    listing = found_in(folder, limit=limit)
    if listing.startswith("found: "):
        return "holds: " + listing[len("found: "):]
    return {"it holds nothing": "holds nothing", "no such folder": "does not exist"}.get(
        listing, listing)


def nearest_listing(path: Path, limit: int = 12) -> str:
    """For a missing ``path``: its nearest existing parent and what that holds
    (``"/data/kitti holds: odometry, raw"``); ``""`` when no parent exists."""
    parent = Path(path).parent
    while not parent.is_dir():
        if parent == parent.parent:
            return ""
        parent = parent.parent
    return f"{parent} {holds(parent, limit)}"
