"""The sweep callback's worker clean-up."""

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
