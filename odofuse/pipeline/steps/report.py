"""The ``report`` step: the run's HTML report."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from odofuse.data.sequence import Sequence
from odofuse.pipeline.artefacts import Calibration
from odofuse.pipeline.runner import StepContext

__all__ = ["report_step"]


def report_step(dataset: Sequence, metrics: dict, calibration: Calibration,
                cfg: Mapping[str, Any], ctx: StepContext) -> dict[str, bytes]:
    """``report``: the run's report files (the runner copies them into the run folder)."""
    from odofuse.report.run_report import render_report  # matplotlib: only on a cache miss

    return render_report(dataset.name, metrics, calibration.sigmas, cfg)
