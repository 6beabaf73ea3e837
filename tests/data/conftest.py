"""A tiny synthetic drive shared by the data-layer tests (generated once per test run)."""

from __future__ import annotations

from pathlib import Path

import pytest

from odofuse.data.loaders import load_synthetic
from odofuse.data.sequence import Sequence
from odofuse.sim.params import CameraRig, GeoTime, Route, SyntheticParams

TINY = SyntheticParams(
    camera=CameraRig(image_width_px=256, image_height_px=96, fx_px=200.0, fy_px=200.0,
                     cx_px=127.5, cy_px=47.5, texture_size_px=512),
    route=Route(n_frames=20, rest_start_s=0.4, max_accel_mps2=8.0),
    geo=GeoTime(date="2030_01_02", drive="0007"))
TINY_SEED = 11


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Cache folder holding the tiny drive of ``TINY`` and ``TINY_SEED``."""
    cache = tmp_path_factory.mktemp("cache")
    load_synthetic(cache, TINY, TINY_SEED)
    return cache


@pytest.fixture(scope="session")
def tiny_seq(tiny_cache: Path) -> Sequence:
    return load_synthetic(tiny_cache, TINY, TINY_SEED)
