"""Shared fixtures.

Real KITTI excerpts live outside the repository, at ``../shared/data`` (or
``$ODOFUSE_SHARED_DATA``). On a user's clone they are absent and the tests that need
them skip with the reason; CI sets ``ODOFUSE_REQUIRE_SHARED_DATA=1`` so that their absence
is a failure there, never a silent skip.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[1]


def _shared_data_root() -> Path:
    env = os.environ.get("ODOFUSE_SHARED_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def kitti_root() -> Path:
    """``.../shared/data/kitti``: holds ``odometry/``, ``raw/`` and ``reference/``."""
    root = _shared_data_root() / "kitti"
    if not (root / "odometry").is_dir():
        msg = f"real KITTI excerpts not found at {root} (set ODOFUSE_SHARED_DATA)"
        if os.environ.get("ODOFUSE_REQUIRE_SHARED_DATA") == "1":
            pytest.fail(msg + "; ODOFUSE_REQUIRE_SHARED_DATA=1 makes this a failure")
        pytest.skip(msg)
    return root


@pytest.fixture(autouse=True)
def _agg_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")


def skip_or_fail(reason: str) -> None:
    """Skip a test whose tool is missing; under CI (``ODOFUSE_CI=1``) fail instead."""
    if os.environ.get("ODOFUSE_CI") == "1":
        pytest.fail(reason + " (ODOFUSE_CI=1: .ci/run must install it)")
    pytest.skip(reason)


def load_benchmark(name: str) -> ModuleType:
    """``benchmarks/<name>.py`` as a module (the benchmarks are scripts, not a package)."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module
