"""Progress bars for long steps (tqdm): frames processed, rate, time left; quiet under CI."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["make_progress", "NullBar"]


class NullBar:
    """A progress bar that shows nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def set_description_str(self, desc: str) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> NullBar:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def make_progress(enabled: bool) -> Callable[..., Any]:
    """A factory ``(description, total, unit="frame") -> bar`` with ``update(n)``,
    ``set_description_str(text)`` and ``close()``.

    Bars are off when ``enabled`` is False, when ``CI`` is set, or when stderr is no TTY.
    """
    quiet = (not enabled) or bool(os.environ.get("CI")) or not sys.stderr.isatty()

    def factory(desc: str, total: int, unit: str = "frame") -> Any:
        if quiet:
            return NullBar()
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, unit=unit, leave=False, dynamic_ncols=True)

    return factory
