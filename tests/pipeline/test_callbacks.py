"""The sweep callback: the worker clean-up and the outcome of a sweep with failed jobs."""

from __future__ import annotations

import sys

from odofuse.pipeline.callbacks import end_idle_workers


def test_end_idle_workers_kills_loky_workers_and_is_a_no_op_without() -> None:
    from joblib import Parallel, delayed

    assert Parallel(n_jobs=2, backend="loky")(delayed(abs)(-i) for i in range(4)) == \
        [0, 1, 2, 3]
    executor = sys.modules["joblib.externals.loky.reusable_executor"]._executor
    workers = list(executor._processes.values())
    assert workers and all(p.is_alive() for p in workers)
    assert end_idle_workers()
    for p in workers:
        p.join(timeout=10)
    assert not any(p.is_alive() for p in workers)
    assert not end_idle_workers()  # none left
    # the next Parallel starts fresh workers
    assert Parallel(n_jobs=2, backend="loky")(delayed(abs)(-1) for _ in range(2)) == [1, 1]
    assert end_idle_workers()


def test_sweep_outcome_exit_code_follows_the_failures(tmp_path) -> None:
    from odofuse.pipeline.callbacks import sweep_outcome
    from odofuse.pipeline.job_status import mark_failed

    for job in ("0", "1", "2", "10"):
        (tmp_path / job / ".hydra").mkdir(parents=True)
    (tmp_path / "plots").mkdir()  # not a job
    assert sweep_outcome(tmp_path).exit_code == 0
    mark_failed(tmp_path / "10", "dataset.drive: not found", "input", 2)
    outcome = sweep_outcome(tmp_path)
    assert outcome.n_jobs == 4 and [j for j, _ in outcome.failures] == ["10"]
    assert outcome.exit_code == 2
    mark_failed(tmp_path / "2", "ValueError: bug", "error", 1)
    assert sweep_outcome(tmp_path).exit_code == 1
    assert [j for j, _ in sweep_outcome(tmp_path).failures] == ["2", "10"]
    mark_failed(tmp_path / "0", "interrupted (Ctrl-C)", "interrupted", 130)
    assert sweep_outcome(tmp_path).exit_code == 130
