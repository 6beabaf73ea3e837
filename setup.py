"""Build hook: ship the top-level ``conf/`` and ``pipelines/`` inside the wheel.

They stay at the repository's top level (where users edit them) and are copied into the
built package as ``odofuse/conf`` and ``odofuse/pipelines``; ``odofuse._resources`` finds
either location. Everything else is declared in ``pyproject.toml``.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
SHIPPED = ("conf", "pipelines")


class BuildPyWithConfig(build_py):
    """``build_py`` that also copies the YAML trees into ``<build>/odofuse/``."""

    def run(self) -> None:
        super().run()
        for name in SHIPPED:
            for src in sorted((ROOT / name).rglob("*.yaml")):
                dest = Path(self.build_lib) / "odofuse" / name / src.relative_to(ROOT / name)
                self.mkpath(str(dest.parent))
                self.copy_file(str(src), str(dest))


setup(cmdclass={"build_py": BuildPyWithConfig})
