"""Reports: tables, plots, Markdown/HTML (matplotlib ``Figure`` + Agg, reproducible PNG).

The names below are loaded on first use (PEP 562): importing one submodule, e.g. the thesis
labels or the run tables that a cached run prints, does not import matplotlib or pandas.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "MODEL_LABELS": "thesis",
    "SENSOR_LABELS": "thesis",
    "THESIS_FIGURES": "thesis",
    "evaluate_files": "evaluate",
    "render_run_report": "run_report",
    "render_sweep_report": "sweep_report",
    "write_run_report": "run_report",
    "write_sweep_report": "sweep_report",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'odofuse.report' has no attribute {name!r}")
    return getattr(importlib.import_module(f"odofuse.report.{_WHERE[name]}"), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_WHERE])
