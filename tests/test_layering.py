"""The layering: core is pure maths, vision is the only OpenCV importer, no cross-imports."""

from __future__ import annotations

from pathlib import Path

import pytest

from odofuse.pipeline.codehash import _all_imports

PKG = Path(__file__).resolve().parents[1] / "odofuse"


def _modules(sub: str) -> list[str]:
    return sorted("odofuse." + ".".join(p.relative_to(PKG).with_suffix("").parts)
                  .removesuffix(".__init__") for p in (PKG / sub).glob("*.py"))


@pytest.mark.parametrize(("layer", "forbidden"), [
    ("core", ("odofuse.vision", "odofuse.data", "odofuse.pipeline", "odofuse.io",
              "odofuse.report", "odofuse.fusion", "cv2", "hydra", "omegaconf")),
    ("fusion", ("odofuse.vision", "odofuse.data", "odofuse.pipeline", "odofuse.io", "cv2",
                "hydra", "omegaconf")),
    ("vision", ("odofuse.data", "odofuse.pipeline", "odofuse.fusion", "hydra", "omegaconf")),
    ("data", ("odofuse.pipeline", "hydra", "omegaconf")),
])
def test_layer_imports(layer: str, forbidden: tuple[str, ...]) -> None:
    bad = {m: [t for t in _all_imports(m) if t.startswith(forbidden)]
           for m in _modules(layer)}
    assert {m: t for m, t in bad.items() if t} == {}


def test_only_vision_imports_opencv() -> None:
    everything = [m for sub in ("core", "fusion", "io", "data", "pipeline", "report")
                  for m in _modules(sub)]
    assert [m for m in everything if "cv2" in _all_imports(m)] == []
