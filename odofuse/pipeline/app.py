"""One Hydra job: ``mode=run``, ``mode=report``, ``mode=evaluate`` or ``mode=cache``.

This is the only module (with ``__main__`` and the sweep callback) that knows about Hydra.
Library functions receive plain config subtrees through the declared DAG.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from odofuse.errors import ConfigError, OdofuseError
from odofuse.pipeline.cache import Cache
from odofuse.pipeline.dag import load_dag
from odofuse.pipeline.job_status import (
    clear_failure,
    hydra_error_line,
    mark_failed,
    one_line,
    remove_leftovers,
)
from odofuse.pipeline.preflight import preflight
from odofuse.pipeline.progress import make_progress
from odofuse.pipeline.runner import StepContext, StepRecord, run_dag

__all__ = ["task", "execute", "write_run_folder", "rebuild_report", "set_threads"]

log = logging.getLogger("odofuse")


def auto_threads(requested: int | None, parallel_jobs: int) -> int:
    """Threads for one job: ``requested``, else this machine's cores shared by the jobs that
    run at once (a single run uses every core; two sweep jobs on 2 cores get one each)."""
    if requested is not None:
        if int(requested) < 1:
            raise ConfigError(f"runtime.threads: must be >= 1, got {requested}")
        return int(requested)
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, cores // max(1, int(parallel_jobs)))


def _parallel_jobs() -> int:
    """How many jobs of this launch run at once (1 for a single run)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    if hc.mode != RunMode.MULTIRUN:
        return 1
    launcher = hc.launcher
    n = launcher.get("n_jobs") if hasattr(launcher, "get") else None
    try:
        return max(1, int(n)) if n is not None and int(n) > 0 else (os.cpu_count() or 1)
    except (TypeError, ValueError):
        return 1


def set_threads(n: int) -> None:
    """Limit OpenCV and BLAS/OpenMP threads of this process (2 sweep jobs share 2 cores)."""
    from odofuse.vision import set_opencv_threads

    set_opencv_threads(n)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(int(n))
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        pass


def task(cfg: DictConfig) -> float | None:
    """The Hydra task function: one run folder per job.

    An input error (:class:`OdofuseError`, exit 2) is one line on stderr and in the job's
    ``odofuse.log``; Ctrl-C is one line and exit 130. A job that fails before any step
    computed leaves no run folder; one that fails later keeps it, marked by ``failed.json``
    (:mod:`odofuse.pipeline.job_status`). In a ``-m`` sweep a failed job is recorded that
    way and returns, so that the other jobs finish (the sweep exits non-zero at the end,
    see :class:`odofuse.pipeline.callbacks.SweepSummary`).
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    job_dir = Path(hc.runtime.output_dir)
    sweep = hc.mode == RunMode.MULTIRUN
    started: list[str] = []  # the steps that computed: a failure after one keeps the folder
    try:
        return _task(cfg, job_dir, on_call=started.append)
    except OdofuseError as exc:
        # once, on stderr (the console handler) and in the run's odofuse.log
        log.error("%s", one_line(exc))
        _record_failure(job_dir, one_line(exc), "input", 2, keep=sweep or bool(started))
        if sweep:
            return None
        raise SystemExit(2) from exc
    except KeyboardInterrupt as exc:
        if not sweep:  # in a sweep the launching process says it, once
            log.error("interrupted%s", "" if not started else f" (run folder {job_dir})")
        _record_failure(job_dir, "interrupted (Ctrl-C)", "interrupted", 130,
                        keep=sweep or bool(started))
        raise SystemExit(130) from exc
    except Exception as exc:
        reason = f"{type(exc).__name__}: {one_line(exc)}"
        if not sweep:  # a bug: Hydra reports it with its traceback
            _record_failure(job_dir, reason, "error", 1, keep=bool(started))
            raise
        log.exception("job failed: %s", one_line(exc))
        _record_failure(job_dir, reason, "error", 1, keep=True)
        return None


def _task(cfg: DictConfig, job_dir: Path, on_call: Callable[[str], None]) -> float | None:
    from hydra.core.hydra_config import HydraConfig

    from odofuse.data.open import normalize_dataset

    plain = _resolved(cfg)
    launch_dir = Path(HydraConfig.get().runtime.cwd)
    for key in ("output_dir", "cache_dir"):
        plain["paths"][key] = str(launch_dir / plain["paths"][key])  # no-op if absolute
    plain["dataset"] = normalize_dataset(plain["dataset"])  # sequence=6 is "06"
    plain["runtime"]["threads"] = auto_threads(plain["runtime"]["threads"], _parallel_jobs())
    set_threads(plain["runtime"]["threads"])
    mode = plain["mode"]
    if mode == "run":
        return run_and_write(plain, job_dir, on_call=on_call)
    if mode == "report":
        rebuild_report(plain)
        return None
    if mode == "evaluate":
        evaluate_mode(plain, job_dir)
        return None
    if mode == "cache":
        from odofuse.pipeline.cache_admin import cache_command

        cache_command(plain)
        remove_leftovers(job_dir)  # nothing of a cache command belongs in a run folder
        return None
    raise ConfigError(f"mode: unknown mode {mode!r}; use run, report, evaluate or cache")


def _resolved(cfg: DictConfig) -> dict[str, Any]:
    """The job's config as plain containers; a value left unset (``???``) or an
    interpolation that does not resolve is a :class:`ConfigError` naming the key."""
    from omegaconf.errors import OmegaConfBaseException

    try:
        return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    except OmegaConfBaseException as exc:
        raise ConfigError(hydra_error_line(exc)) from exc


def _record_failure(job_dir: Path, message: str, kind: str, code: int, keep: bool) -> None:
    """Mark ``job_dir`` failed (``keep``), else remove what Hydra left there."""
    try:
        if keep:
            mark_failed(job_dir, message, kind, code)
        else:
            remove_leftovers(job_dir)
    except OSError as err:  # pragma: no cover - a read-only or vanished folder
        log.warning("could not record the failure in %s: %s", job_dir, err)


def execute(
    plain: Mapping[str, Any],
    wanted: tuple[str, ...] = ("report",),
    compute: bool = True,
    on_call: Callable[[str], None] | None = None,
) -> tuple[dict[str, Any], list[StepRecord]]:
    """Run the declared DAG for a resolved config (plain containers); ``on_call(step)``
    is called before each step that computes (a cache miss)."""
    from odofuse.io.locks import release_held

    dag = load_dag()
    cache = Cache(Path(plain["paths"]["cache_dir"]))
    sensors = plain["sensors"]["use"]
    if compute:
        preflight(dag, plain, sensors, wanted)  # errors before work: nothing runs or caches
    ctx = StepContext(progress=make_progress(bool(plain["runtime"]["progress"])))
    try:
        return run_dag(dag, plain, cache, sensors, wanted, ctx=ctx, compute=compute,
                       on_call=on_call)
    finally:
        release_held()  # the cache entries this run read may be pruned again


def run_and_write(plain: Mapping[str, Any], run_dir: Path,
                  on_call: Callable[[str], None] | None = None) -> float | None:
    """``mode=run``: execute the DAG, then write the run-folder contract into ``run_dir``."""
    results, records = execute(plain, on_call=on_call)
    write_run_folder(run_dir, plain, results["metrics"], results["report"], records)
    print_summary(results["metrics"], thesis=plain["experiment"]["name"] == "thesis")
    return _headline(results["metrics"])


def print_summary(metrics: Mapping[str, Any], thesis: bool) -> None:
    """Print the run's tables: the thesis's Tables 4-7 layout, and the standard metrics."""
    from odofuse.report.notes import leakage_note
    from odofuse.report.run_report import rms_table, sigma_table, standard_table

    note = metrics.get("info", {}).get("evaluation", "")
    if note.startswith("no ground truth"):
        print(note)
        print()
    truth = metrics.get("info", {}).get("truth")  # a truth of positions only says so
    if truth:
        print(f"ground truth: {truth}")
        print()
    leak = leakage_note(metrics.get("calibration"))
    if leak:
        print(leak)
        print()
    tables = [standard_table(metrics["models"])]
    if thesis:
        tables = [sigma_table(metrics.get("sigmas")), rms_table(metrics["models"]), *tables]
    for table in tables:
        print(table.to_markdown())
        print()


def _headline(metrics: Mapping[str, Any]) -> float | None:
    models = metrics.get("models", {})
    if not models:
        return None
    from odofuse.core.model_name import ModelName

    last = [m for m in models if not ModelName.parse(m).causal][-1]
    value = models[last].get("ate_rmse_m")
    return None if value is None else float(value)


def _one_pose_per_frame(traj: Any, frame_t_s: Any) -> bool:
    """Whether ``traj`` has exactly one pose at each frame time (KITTI files have no times)."""
    import numpy as np

    if frame_t_s is None:
        return True
    frame_t_s = np.asarray(frame_t_s, dtype=float)
    return len(traj) == len(frame_t_s) and bool(
        np.allclose(traj.t_s, frame_t_s, rtol=0.0, atol=1e-6))


def _trajectory_files(metrics: Mapping[str, Any]) -> dict[str, bytes]:
    """``trajectories/<model>.tum.txt`` for every model and the ground truth, and
    ``<model>.kitti.txt`` (no timestamps: line k is frame k) only for those with one pose per
    frame; a model with gaps (GPS alone where fixes are missing) is written as TUM only, and
    so is a truth of positions only (its TUM file opens with a ``#`` line saying so).
    These are the tracks scored. For a drive with GPS (``metrics["geo"]``), every track in
    WGS84 too: ``trajectories/tracks.geojson`` and ``tracks.kml``."""
    from odofuse.io.trajectory_files import POSITIONS_ONLY_HEADER, kitti_poses_text, tum_text

    files: dict[str, bytes] = {}
    frame_t_s = metrics.get("frame_t_s")
    tracks = dict(metrics.get("trajectories", {}))
    if metrics.get("ground_truth") is not None:
        tracks["ground_truth"] = metrics["ground_truth"]
    # a truth of positions only: its identity rotations are no truth, so its TUM file says
    # so and it gets no KITTI file (whose errors need the attitude)
    positions_only = not metrics.get("info", {}).get("truth_has_orientation", True)
    for model, traj in tracks.items():
        bare = positions_only and model == "ground_truth"
        if _one_pose_per_frame(traj, frame_t_s) and not bare:
            files[f"trajectories/{model}.kitti.txt"] = kitti_poses_text(
                traj.T_world_body).encode()
        head = POSITIONS_ONLY_HEADER + "\n" if bare else ""
        files[f"trajectories/{model}.tum.txt"] = (head + tum_text(traj)).encode()
    if metrics.get("geo") is not None:
        from odofuse.io.geo_files import map_files

        for name, text in map_files(tracks, metrics["geo"]).items():
            files[f"trajectories/{name}"] = text.encode()
    return files


def write_run_folder(
    run_dir: Path,
    plain: Mapping[str, Any],
    metrics: Mapping[str, Any],
    report_files: Mapping[str, bytes],
    records: list[StepRecord],
) -> None:
    """Write the run-folder contract; files appear whole or not at all.

    Everything is written into a staging folder inside ``run_dir`` first and moved into place
    only when all of it has been written, so a failing run leaves no half-written contract.
    """
    files: dict[str, bytes] = {
        "config.yaml": OmegaConf.to_yaml(OmegaConf.create(dict(plain))).encode(),
        "steps.json": json.dumps([r.as_json() for r in records], indent=1).encode(),
        "metrics.json": json.dumps(_json_metrics(metrics), indent=1, sort_keys=True).encode(),
    }
    files.update(_trajectory_files(metrics))
    from odofuse.io.covariance_files import covariance_files

    files.update(covariance_files(metrics.get("covariances") or {}))
    files.update(report_files)
    run_dir.mkdir(parents=True, exist_ok=True)
    staging = run_dir / f".partial-{uuid.uuid4().hex[:8]}"
    try:
        for rel, data in files.items():
            path = staging / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        for rel in files:
            target = run_dir / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / rel, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    clear_failure(run_dir)
    log.info("run folder: %s", run_dir)


def _json_metrics(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """``metrics.json``: per model its figures (units in the keys), plus run facts."""
    out: dict[str, Any] = {"models": {}}
    for model, figures in metrics.get("models", {}).items():
        out["models"][model] = {k: _finite_or_none(v) for k, v in figures.items()}
    for key in ("frame", "sigmas", "calibration", "info"):
        if key in metrics:
            out[key] = _jsonable(metrics[key])
    return out


def _finite_or_none(v: Any) -> Any:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return v
    return f if f == f and abs(f) != float("inf") else None


def _jsonable(obj: Any) -> Any:
    import dataclasses

    import numpy as np

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, frozenset, set)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist() if obj.size <= 16 else f"array{obj.shape}"
    if isinstance(obj, (np.floating, float)):
        return _finite_or_none(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def rebuild_report(plain: Mapping[str, Any]) -> list[Path]:
    """``mode=report report.run_dir=DIR``: rebuild a run's (or a sweep's) tables and plots.

    Reads the resolved ``config.yaml`` of each run, fetches every artefact from the cache
    (computing nothing: a missing entry is an error) and rewrites the report files.
    """
    from odofuse.pipeline.run_folders import report_runs, run_config
    from odofuse.report.run_report import render_report

    root, runs, failed = report_runs(plain["report"]["run_dir"])
    for run in runs:
        job = run_config(run)
        job["runtime"] = dict(plain["runtime"])
        results, records = execute(job, wanted=("metrics", "calibration", "dataset"),
                                   compute=False)
        report = render_report(results["dataset"].name, results["metrics"],
                               results["calibration"].sigmas,
                               {**{k: job[k] for k in ("report", "sensors", "experiment")},
                                "fusion.estimator": job["fusion"]["estimator"]})
        write_run_folder(run, job, results["metrics"], report, records)
    if len(runs) + len(failed) > 1 or root not in runs:
        from odofuse.pipeline.callbacks import write_sweep_summary

        write_sweep_summary(root)
    return runs


def evaluate_mode(plain: Mapping[str, Any], run_dir: Path) -> dict[str, float]:
    """``mode=evaluate``: metrics of ``eval.estimate`` against ``eval.reference``."""
    from odofuse.report.evaluate import evaluate_to_folder, evaluation_table

    ev = plain["eval"]
    if not ev["estimate"] or not ev["reference"]:
        raise ConfigError("eval.estimate and eval.reference: both files are required")
    figures, path = evaluate_to_folder(Path(ev["estimate"]), Path(ev["reference"]), run_dir,
                                       fmt=ev["format"], align=ev["align"])
    print(evaluation_table(figures, ev["align"]).to_markdown())
    print(f"metrics.json: {path}")
    return figures
