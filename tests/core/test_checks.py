"""The settings checker: each rule passes and fails where it says, and messages name the key."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from odofuse.core.checks import (
    above,
    all_of,
    any_of,
    at_least,
    at_most,
    below,
    between,
    check,
    finite,
    multiple_of,
    odd,
    one_of,
    optional,
    require,
)
from odofuse.errors import ConfigError


@dataclass(frozen=True)
class _S:
    n: object = 16
    mode: object = "a"


@pytest.mark.parametrize(("rule", "good", "bad"), [
    (above(0), 1e-9, 0),
    (at_least(0), 0, -1e-9),
    (below(1), 0.999, 1),
    (at_most(1), 1, 1.0001),
    (between(0, 1), 1, 1.5),
    (between(0, 1, open_lo=True), 0.5, 0),
    (between(0, 1, open_hi=True), 0, 1),
    (one_of("a", "b"), "b", "c"),
    (odd(), 5, 4),
    (multiple_of(16), 128, 100),
    (finite(), 3.0, float("inf")),
    (optional(above(0)), None, -1),
    (all_of(above(0), multiple_of(16)), 16, -16),
    (any_of(one_of(0), above(1)), 0, 0.5),
])
def test_rule_passes_and_fails(rule, good, bad) -> None:
    assert rule.holds(good)
    assert not rule.holds(bad)


@pytest.mark.parametrize("bad", [float("nan"), True, "x", None])
def test_numeric_rules_reject_nan_bools_and_wrong_types(bad) -> None:
    assert not above(-1).holds(bad)
    assert not between(-10, 10).holds(bad)


def test_check_names_the_key_the_rule_and_the_value() -> None:
    check(_S(), "depth.sgbm", n=all_of(above(0), multiple_of(16)), mode=one_of("a"))
    with pytest.raises(ConfigError, match=r"^depth\.sgbm\.n: must be > 0 and a multiple of 16, "
                                          r"got 100$"):
        check(_S(n=100), "depth.sgbm", n=all_of(above(0), multiple_of(16)))
    with pytest.raises(ConfigError, match=r"depth\.sgbm\.mode: must be one of a, b, got 'z'"):
        check(_S(mode="z"), "depth.sgbm", mode=one_of("a", "b"))


def test_require_raises_its_message() -> None:
    require(True, "never")
    with pytest.raises(ConfigError, match="^vo: min_depth_m < max_depth_m$"):
        require(False, "vo: min_depth_m < max_depth_m")
