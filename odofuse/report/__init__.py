"""Reports: tables, plots, Markdown/HTML (matplotlib ``Figure`` + Agg, reproducible PNG)."""

from odofuse.report.evaluate import evaluate_files
from odofuse.report.run_report import render_run_report, write_run_report
from odofuse.report.sweep_report import render_sweep_report, write_sweep_report
from odofuse.report.thesis import MODEL_LABELS, SENSOR_LABELS, THESIS_FIGURES

__all__ = [
    "MODEL_LABELS",
    "SENSOR_LABELS",
    "THESIS_FIGURES",
    "evaluate_files",
    "render_run_report",
    "render_sweep_report",
    "write_run_report",
    "write_sweep_report",
]
