"""Where the packaged YAML lives: ``conf/`` (Hydra) and ``pipelines/`` (the step DAG).

In a source checkout (and an editable install) both folders sit at the repository's top
level, beside the ``odofuse`` package. A built wheel carries copies of them inside the
package (``odofuse/conf``, ``odofuse/pipelines``; see ``setup.py``), so an installed odofuse
finds them from any working folder.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["resource_dir", "conf_dir", "pipelines_dir"]

_PACKAGE = Path(__file__).resolve().parent


def resource_dir(name: str) -> Path:
    """The folder ``name`` (``"conf"`` or ``"pipelines"``): the packaged copy first.

    Raises
    ------
    FileNotFoundError
        When neither ``odofuse/<name>`` nor ``<repo>/<name>`` exists (a broken install).
    """
    for candidate in (_PACKAGE / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"odofuse: no {name}/ folder in {_PACKAGE} or {_PACKAGE.parent}: "
                            "the installation is incomplete (reinstall odofuse)")


def conf_dir() -> Path:
    """The Hydra config folder (``config.yaml`` and the config groups)."""
    return resource_dir("conf")


def pipelines_dir() -> Path:
    """The folder of the step-DAG declarations (``odometry.yaml``)."""
    return resource_dir("pipelines")
