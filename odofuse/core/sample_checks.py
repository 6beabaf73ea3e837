"""Which samples of a sensor stream are bad: a non-finite time or value, or a time out of order.

One rule for the online API (:class:`odofuse.online.OnlineFusion`, one sample at a time:
:func:`sample_fault`) and for readers (whole arrays: :func:`check_samples`), so that a
stream read from a file and the same stream fed live drop the same samples. A sample is in
order when its time is strictly after that of every sample kept before it (the causal rule:
a repeated time and a time that runs backwards are both out of order, and the samples that
follow a reversal are judged against the last kept time, not against their bad neighbour).
A non-finite sample is not kept, so it does not move that time. Pure numpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["NONFINITE", "OUT_OF_ORDER", "SampleCheck", "check_samples", "sample_fault",
           "time_gaps"]

NONFINITE = "nonfinite"
"""Reason of a sample whose time or a value is NaN or infinite."""
OUT_OF_ORDER = "out_of_order"
"""Reason of a sample whose time is not after the last kept sample's (repeat or reversal)."""


def sample_fault(t_s: float, values: Mapping[str, np.ndarray], t_last_s: float | None
                 ) -> tuple[str, str] | None:
    """Why one sample is bad, or None when it is good.

    Parameters
    ----------
    t_s : the sample's time (s).
    values : ``{name: array}`` of the sample's values (e.g. ``{"accel_mps2": f}``).
    t_last_s : time of the last sample kept from the same stream (None: none yet).

    Returns
    -------
    None, or ``(reason, detail)``: reason :data:`NONFINITE` or :data:`OUT_OF_ORDER`, and a
    phrase naming what is wrong (e.g. ``"gyro_radps = [nan 0. 0.]"``).
    """
    t = float(t_s)
    if not np.isfinite(t):
        return NONFINITE, f"time t_s = {t}"
    for name, value in values.items():
        v = np.asarray(value, float)
        if not np.all(np.isfinite(v)):
            return NONFINITE, f"{name} = {np.array2string(v, precision=4)}"
    if t_last_s is not None and not t > t_last_s:
        what = "a repeat" if t == t_last_s else "a reversal"
        return OUT_OF_ORDER, (f"time {t!r} s is not after the last kept sample's "
                              f"{float(t_last_s)!r} s ({what})")
    return None


@dataclass(frozen=True)
class SampleCheck:
    """Bad samples of one stream (:func:`check_samples`).

    Attributes
    ----------
    t_s : (N,) the stream's times (s), as given.
    nonfinite : (N,) bool, a time or a value is NaN or infinite.
    out_of_order : (N,) bool, finite, but the time is not after the last kept sample's.
    """

    t_s: np.ndarray
    nonfinite: np.ndarray
    out_of_order: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool: the samples kept."""
        return ~(self.nonfinite | self.out_of_order)

    @property
    def n_bad(self) -> int:
        """Number of samples dropped."""
        return int(np.count_nonzero(~self.ok))

    def counts(self) -> dict[str, int]:
        """``{NONFINITE: n, OUT_OF_ORDER: n}``."""
        return {NONFINITE: int(np.count_nonzero(self.nonfinite)),
                OUT_OF_ORDER: int(np.count_nonzero(self.out_of_order))}

    def first_bad(self) -> int | None:
        """Index of the first bad sample (None: all good)."""
        bad = np.flatnonzero(~self.ok)
        return int(bad[0]) if len(bad) else None

    def describe(self, what: str = "samples") -> str:
        """One line for an error message or a log, e.g. ``"imu: 2 of 100 samples bad (1
        non-finite, first at index 3, t = 0.3 s; 1 out of order, first at index 7, t =
        0.6 s)"``; ``"imu: all 100 samples good"`` when none is."""
        n = len(self.t_s)
        if self.n_bad == 0:
            return f"{what}: all {n} samples good"
        parts = []
        for label, mask in (("non-finite", self.nonfinite), ("out of order", self.out_of_order)):
            idx = np.flatnonzero(mask)
            if len(idx):
                parts.append(f"{len(idx)} {label}, first at index {idx[0]}, "
                             f"t = {float(self.t_s[idx[0]])!r} s")
        return f"{what}: {self.n_bad} of {n} samples bad ({'; '.join(parts)})"


def check_samples(t_s: np.ndarray, values: Mapping[str, np.ndarray] | None = None
                  ) -> SampleCheck:
    """The bad samples of a whole stream, by the rule of :func:`sample_fault`.

    Parameters
    ----------
    t_s : (N,) sample times (s), in the order the samples were recorded.
    values : ``{name: (N, ...) array}`` of the samples' values (None: times only).

    Returns
    -------
    SampleCheck. ``t_s[check.ok]`` is strictly increasing and every kept value finite.

    Raises
    ------
    ValueError
        ``t_s`` is not one-dimensional, or a value array's length differs from it.
    """
    t = np.asarray(t_s, float)
    if t.ndim != 1:
        raise ValueError(f"check_samples: t_s must be (N,), got shape {t.shape}")
    nonfinite = ~np.isfinite(t)
    for name, value in (values or {}).items():
        v = np.asarray(value, float)
        if len(v) != len(t):
            raise ValueError(f"check_samples: {name} has {len(v)} rows, t_s {len(t)}")
        nonfinite |= ~np.all(np.isfinite(v.reshape(len(t), -1)), axis=1)
    # kept time so far, before each sample: a running maximum over the finite samples
    # (a finite sample is kept exactly when it is after all kept before it, so the last kept
    # time is the maximum of the finite times before it)
    t_fin = np.where(nonfinite, -np.inf, t)
    before = np.concatenate([[-np.inf], np.maximum.accumulate(t_fin)[:-1]]) if len(t) else t
    out_of_order = ~nonfinite & ~(t > before)
    return SampleCheck(t, nonfinite, out_of_order)


def time_gaps(t_s: np.ndarray, max_gap_s: float) -> np.ndarray:
    """Indices ``k`` of the samples whose interval from sample ``k - 1`` exceeds
    ``max_gap_s`` (seconds; ``t_s`` strictly increasing, e.g. ``t_s[check.ok]``)."""
    t = np.asarray(t_s, float)
    return np.flatnonzero(np.diff(t) > float(max_gap_s)) + 1
