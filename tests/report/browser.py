"""Headless Chromium for the report tests: a screenshot of a page and the DOM a probe script
writes into it (one launch recipe for every browser test)."""

from __future__ import annotations

import html as html_lib
import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

from tests.conftest import skip_or_fail

__all__ = ["chromium", "screenshot", "probe"]


def chromium() -> str:
    """The Chromium executable; skips (fails under CI) where none is installed."""
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    skip_or_fail("chromium not installed (Debian: apt-get install -y chromium)")
    raise AssertionError("unreachable")  # skip_or_fail raises


def _args(tmp_path: Path, window: tuple[int, int]) -> list[str]:
    return [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--hide-scrollbars", f"--user-data-dir={tmp_path / 'profile'}",
            f"--window-size={window[0]},{window[1]}"]


def screenshot(page: Path, shot: Path, tmp_path: Path, window: tuple[int, int]) -> Path:
    """``shot``: a PNG of ``page`` in a ``window`` (width, height) px browser window."""
    subprocess.run([*_args(tmp_path, window), f"--screenshot={shot}", page.resolve().as_uri()],
                   capture_output=True, timeout=120, check=False)
    assert shot.is_file(), "chromium wrote no screenshot"
    return shot


def probe(page: Path, script: str, tmp_path: Path, window: tuple[int, int]) -> Any:
    """The JSON that ``script`` (a ``<script>`` writing ``<pre id="probe">``) leaves in
    ``page`` once it has loaded in a ``window`` px browser window."""
    probed = tmp_path / f"probe_{page.name}"
    probed.write_text(page.read_text().replace("</body>", script + "</body>"))
    dom = subprocess.run([*_args(tmp_path, window), "--virtual-time-budget=5000", "--dump-dom",
                          probed.resolve().as_uri()], capture_output=True, text=True,
                         timeout=120, check=False).stdout
    found = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
    assert found, dom[-2000:]
    return json.loads(html_lib.unescape(found.group(1)))
