"""Which folders ``mode=report`` rebuilds: runs, sweeps of runs, and failed jobs it skips.

A run folder holds :data:`RUN_FILES`; a sweep folder holds runs (and failed jobs, marked by
``failed.json``, see :mod:`odofuse.pipeline.job_status`) in its sub-folders. Anything else
(a config folder, a folder that does not exist) is a :class:`ConfigError` saying so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from odofuse.errors import ConfigError, DataFormatError
from odofuse.pipeline.job_status import hydra_error_line, read_failure

__all__ = ["RUN_FILES", "is_run", "report_runs", "run_config"]

RUN_FILES = ("config.yaml", "steps.json", "metrics.json")


def is_run(folder: Path) -> bool:
    """Whether ``folder`` holds a run's contract (:data:`RUN_FILES`)."""
    return all((folder / name).is_file() for name in RUN_FILES)


def report_runs(run_dir: str | None) -> tuple[Path, list[Path], list[Path]]:
    """``(root, runs, failed jobs)`` of ``report.run_dir``: the folder itself when it is a
    run (it holds ``config.yaml``, ``steps.json`` and ``metrics.json``), else its
    sub-folders that are (a sweep); failed jobs (``failed.json``) are not rebuilt.

    Raises
    ------
    ConfigError
        When ``run_dir`` is unset, missing, a failed run, or neither a run nor a sweep.
    """
    from odofuse.io.listing import nearest_listing

    if not run_dir:
        raise ConfigError("report.run_dir: give the run or sweep folder to rebuild")
    root = Path(run_dir)
    if not root.is_dir():
        near = nearest_listing(root)
        raise ConfigError(f"report.run_dir: {root} does not exist" + (f" ({near})" if near
                                                                      else ""))
    if is_run(root):
        return root, [root], []
    failure = read_failure(root)
    if failure is not None:
        raise ConfigError(f"report.run_dir: {root} is a failed run ({failure['error']}): "
                          "nothing to rebuild")
    subs = sorted((p for p in root.iterdir() if p.is_dir()), key=lambda p: p.name)
    runs = [p for p in subs if is_run(p)]
    failed = [p for p in subs if not is_run(p) and read_failure(p) is not None]
    if not runs and not failed:
        raise ConfigError(f"report.run_dir: {root} is not a run or sweep folder (a run holds "
                          f"{', '.join(RUN_FILES)}; a sweep, runs in its sub-folders)")
    return root, runs, failed


def run_config(run: Path) -> dict[str, Any]:
    """The resolved ``config.yaml`` of a run folder (a DataFormatError naming it if bad)."""
    import yaml
    from omegaconf.errors import OmegaConfBaseException

    path = run / "config.yaml"
    try:
        job = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    except (OmegaConfBaseException, yaml.YAMLError, OSError) as exc:
        raise DataFormatError(f"not a run's config: {hydra_error_line(exc)}", path) from exc
    missing = [k for k in ("paths", "dataset", "sensors", "fusion", "report", "experiment")
               if not isinstance(job, dict) or k not in job]
    if missing:
        raise DataFormatError(f"not a run's config: no {', '.join(missing)}", path)
    return job
