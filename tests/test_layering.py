"""The layering: core is pure maths, vision and the simulator's renderer are the only OpenCV
importers, no cross-imports."""

from __future__ import annotations

from pathlib import Path

import pytest

from odofuse.pipeline.codehash import _all_imports

PKG = Path(__file__).resolve().parents[1] / "odofuse"

OPENCV_OUTSIDE_VISION = ("odofuse.sim.render",)
"""The modules outside odofuse.vision that may import OpenCV."""


def _modules(sub: str) -> list[str]:
    """Every module of package ``odofuse.<sub>``, its sub-packages' included."""
    return sorted("odofuse." + ".".join(p.relative_to(PKG).with_suffix("").parts)
                  .removesuffix(".__init__") for p in (PKG / sub).rglob("*.py"))


def test_modules_walks_sub_packages() -> None:
    """_modules lists the modules of a package's sub-packages and the sub-packages."""
    assert {"odofuse.sim", "odofuse.sim.render"} <= set(_modules(""))


@pytest.mark.parametrize(("layer", "forbidden"), [
    ("core", ("odofuse.vision", "odofuse.data", "odofuse.pipeline", "odofuse.io",
              "odofuse.report", "odofuse.fusion", "odofuse.sim", "cv2", "hydra", "omegaconf")),
    ("fusion", ("odofuse.vision", "odofuse.data", "odofuse.pipeline", "odofuse.io",
                "odofuse.sim", "cv2", "hydra", "omegaconf")),
    ("vision", ("odofuse.data", "odofuse.pipeline", "odofuse.fusion", "odofuse.sim", "hydra",
                "omegaconf")),
    ("sim", ("odofuse.data", "odofuse.pipeline", "odofuse.fusion", "odofuse.report", "hydra",
             "omegaconf")),
    ("data", ("odofuse.pipeline", "hydra", "omegaconf")),
])
def test_layer_imports(layer: str, forbidden: tuple[str, ...]) -> None:
    bad = {m: [t for t in _all_imports(m) if t.startswith(forbidden)]
           for m in _modules(layer)}
    assert {m: t for m, t in bad.items() if t} == {}


def test_only_vision_and_the_renderer_import_opencv() -> None:
    everything = [m for sub in ("core", "fusion", "io", "data", "pipeline", "report", "sim")
                  for m in _modules(sub)]
    users = [m for m in everything if "cv2" in _all_imports(m)]
    assert users == list(OPENCV_OUTSIDE_VISION)
