"""Declarative range checks for settings dataclasses: one helper, one message format.

A settings dataclass validates itself in ``__post_init__`` with one :func:`check` call that
maps each field to a :class:`Rule`; a value that breaks its rule raises
:class:`~odofuse.errors.ConfigError` naming the full config key, the rule and the value::

    def __post_init__(self) -> None:
        check(self, "depth.sgbm", num_disparities=all_of(above(0), multiple_of(16)),
              block_size=all_of(at_least(1), odd()), mode=one_of(*SGBM_MODES))

gives ``depth.sgbm.num_disparities: must be > 0 and a multiple of 16, got 100``. A check
that relates two fields is a :func:`require` with its own message.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from odofuse.errors import ConfigError

__all__ = ["Rule", "check", "require", "above", "at_least", "at_most", "below", "between",
           "one_of", "odd", "multiple_of", "finite", "optional", "all_of", "any_of"]


@dataclass(frozen=True)
class Rule:
    """A test on one value and what it says (``"> 0"``, ``"one of sgbm, bm"``)."""

    test: Callable[[Any], bool]
    says: str

    def holds(self, value: Any) -> bool:
        """Whether ``value`` passes (a test that raises on a wrong type fails)."""
        try:
            return bool(self.test(value))
        except (TypeError, ValueError):
            return False


def check(obj: Any, prefix: str, **rules: Rule) -> None:
    """Check fields of ``obj`` against their rules, in the order given.

    Parameters
    ----------
    obj : the settings object (its attributes are read by name).
    prefix : the config key of ``obj`` (``"vo"``, ``"fusion.joint.nhc"``); messages name
        ``prefix.field``.
    **rules : field name -> :class:`Rule`.

    Raises
    ------
    ConfigError
        The first field whose value breaks its rule.
    """
    for name, rule in rules.items():
        value = getattr(obj, name)
        if not rule.holds(value):
            raise ConfigError(f"{prefix}.{name}: must be {rule.says}, got {value!r}")


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigError` with ``message`` unless ``condition`` (cross-field checks)."""
    if not condition:
        raise ConfigError(message)


def _num(x: Any) -> float:
    if isinstance(x, bool):
        raise TypeError("a bool is not a number")
    return float(x)


def above(lo: float) -> Rule:
    """``x > lo`` (NaN fails)."""
    return Rule(lambda x: _num(x) > lo, f"> {lo:g}")


def at_least(lo: float) -> Rule:
    """``x >= lo`` (NaN fails)."""
    return Rule(lambda x: _num(x) >= lo, f">= {lo:g}")


def below(hi: float) -> Rule:
    """``x < hi`` (NaN fails)."""
    return Rule(lambda x: _num(x) < hi, f"< {hi:g}")


def at_most(hi: float) -> Rule:
    """``x <= hi`` (NaN fails)."""
    return Rule(lambda x: _num(x) <= hi, f"<= {hi:g}")


def between(lo: float, hi: float, *, open_lo: bool = False, open_hi: bool = False) -> Rule:
    """``lo <= x <= hi``, each end open on request (NaN fails)."""
    left, right = ("(" if open_lo else "["), (")" if open_hi else "]")

    def test(x: Any) -> bool:
        v = _num(x)
        return (v > lo if open_lo else v >= lo) and (v < hi if open_hi else v <= hi)

    return Rule(test, f"in {left}{lo:g}, {hi:g}{right}")


def one_of(*values: Any) -> Rule:
    """``x`` is one of ``values``."""
    return Rule(lambda x: x in values, "one of " + ", ".join(str(v) for v in values))


def odd() -> Rule:
    """An odd integer."""
    return Rule(lambda x: int(x) == x and int(x) % 2 == 1, "odd")


def multiple_of(n: int) -> Rule:
    """An integer multiple of ``n``."""
    return Rule(lambda x: int(x) == x and int(x) % n == 0, f"a multiple of {n}")


def finite() -> Rule:
    """A finite number."""
    return Rule(lambda x: math.isfinite(_num(x)), "finite")


def optional(rule: Rule) -> Rule:
    """``None``, or a value passing ``rule``."""
    return Rule(lambda x: x is None or rule.holds(x), f"None or {rule.says}")


def all_of(*rules: Rule) -> Rule:
    """Every rule holds."""
    return Rule(lambda x: all(r.holds(x) for r in rules), " and ".join(r.says for r in rules))


def any_of(*rules: Rule) -> Rule:
    """At least one rule holds (``any_of(one_of(0), above(1))``: 0 for off, or > 1)."""
    return Rule(lambda x: any(r.holds(x) for r in rules), " or ".join(r.says for r in rules))
