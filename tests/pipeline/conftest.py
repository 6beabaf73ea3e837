"""Tiny synthetic drives and composed configs for the pipeline tests."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from odofuse.__main__ import CONF_DIR
from odofuse.pipeline.config import register_configs

# A 6 s drive at 320x120 px: every step runs in a few seconds.
TINY = [
    "dataset.synthetic.route.n_frames=60",
    "dataset.synthetic.camera.image_width_px=320",
    "dataset.synthetic.camera.image_height_px=120",
    "dataset.synthetic.camera.fx_px=250",
    "dataset.synthetic.camera.fy_px=250",
    "dataset.synthetic.camera.cx_px=159.5",
    "dataset.synthetic.camera.cy_px=59.5",
    "dataset.synthetic.camera.texture_size_px=512",
    "dataset.synthetic.route.rest_start_s=1.0",
    "fusion.particles=200",  # every cascade stage; the other estimators ignore it
    "runtime.progress=false",
]


def compose_plain(output_dir: Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Compose ``conf/config.yaml`` with the tiny drive, resolved to plain containers."""
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR)):
        cfg = compose("config", overrides=[f"paths.output_dir={output_dir}", *TINY,
                                           *(overrides or [])])
    return OmegaConf.to_container(cfg, resolve=True)


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One output folder (and cache) shared by the tests: the tiny drive is made once."""
    return tmp_path_factory.mktemp("outputs")


@pytest.fixture
def counter() -> tuple[Counter, Callable[[str], None]]:
    calls: Counter = Counter()
    return calls, lambda name: calls.update([name])
