"""The one time-association rule (seeded property tests)."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.timing import associate


def _brute(tq: np.ndarray, tr: np.ndarray, tol: float) -> tuple[list[int], list[int]]:
    pairs, used = [], set()
    for i, t in enumerate(tq):
        d = np.abs(tr - t)
        j = int(np.flatnonzero(d == d.min())[0])  # ties: the earlier reference
        if d[j] <= tol and j not in used:
            used.add(j)
            pairs.append((i, j))
    return [p[0] for p in pairs], [p[1] for p in pairs]


@pytest.mark.parametrize("seed", range(20))
def test_associate_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    tr = np.sort(rng.uniform(0, 10, rng.integers(1, 60)))
    near = tr[rng.random(len(tr)) < 0.5]
    tq = np.sort(np.concatenate([near + rng.normal(0, 0.02, len(near)),
                                 rng.uniform(-1, 11, rng.integers(0, 60))]))
    tol = float(rng.uniform(0.01, 0.3))
    i, j = associate(tq, tr, tol)
    bi, bj = _brute(tq, tr, tol)
    assert i.tolist() == bi and j.tolist() == bj


def test_ties_go_to_the_earlier_reference_and_pairs_are_one_to_one() -> None:
    i, j = associate(np.array([1.0]), np.array([0.5, 1.5]), 0.5)
    assert (i.tolist(), j.tolist()) == ([0], [0])
    i, j = associate(np.array([1.0, 1.01]), np.array([1.005]), 0.01)
    assert (i.tolist(), j.tolist()) == ([0], [0])
    i, j = associate(np.array([0.0, 5.0]), np.array([0.3]), 0.2)
    assert len(i) == 0 and len(j) == 0
    assert associate(np.array([]), np.array([1.0]), 1.0)[0].size == 0
