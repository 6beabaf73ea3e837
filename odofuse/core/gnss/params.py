"""GPS sensor settings (config group ``gps``): service class, error model, outages and the
NMEA log that may replace a dataset's fixes, and whether the error model applies."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.checks import above, all_of, at_least, check, finite, one_of, optional, require
from odofuse.core.gnss.accuracy import sigma_per_axis_m

__all__ = ["GPS_ERROR_MODELS", "TRUTH_GRADE_DATASETS", "GpsParams", "resolve_simulate"]

#: Values of ``gps.error_model``.
GPS_ERROR_MODELS: tuple[str, ...] = ("white", "gauss_markov")

#: Dataset kinds (``Sequence.name`` up to its first ``/``) whose fixes are the truth:
#: KITTI's OXTS (RTK-grade, the reference of the benchmark) and odofuse's synthetic drives.
#: ``gps.simulate=null`` adds the error model to these and to no other.
TRUTH_GRADE_DATASETS: tuple[str, ...] = ("kitti_raw", "kitti_odometry", "synthetic")

_NMEA_BAD_POLICIES = ("error", "skip")  # odofuse.io.nmea.NMEA_BAD_POLICIES


@dataclass(frozen=True)
class GpsParams:
    """GPS sensor model parameters (config group ``gps``).

    Attributes
    ----------
    service : GPS service class, key of :data:`SERVICE_ACCURACY_M`.
    accuracy_unit : the measure (Table 3) in which the service figure is quoted.
    sigma_m : explicit horizontal per-axis sigma (m), overriding the service figure.
    vertical_factor : vertical sigma = ``vertical_factor`` x horizontal sigma.
    outages_s : ``(start, end)`` windows in seconds from the first fix; fixes with
        ``start <= t - t0 < end`` are removed.
    error_model : ``"white"`` (independent per fix) or ``"gauss_markov"`` (first-order
        Gauss-Markov per axis, std :attr:`sigma_enu_m`, correlation time
        ``correlation_time_s``).
    correlation_time_s : correlation time of the ``gauss_markov`` errors (s).
    multipath_rate_hz : mean rate of multipath jumps (per second; 0: none), either model.
    multipath_m : horizontal size of a jump (m; each jump draws ``U(0.5, 1.5) x`` it, in a
        random direction). multipath_duration_s : how long a jump's offset lasts (s).
    simulate : add the error model above to the fixes (True: the fixes are a truth to
        degrade, KITTI's OXTS), or use them as recorded (False: a real receiver's fixes);
        None: by the dataset (:func:`resolve_simulate`). With False, ``sigma_m`` is the
        filter's figure for fixes that state no covariance, and the service class is unused.
    nmea_path : an NMEA 0183 log (GGA, RMC for the date) whose fixes replace the dataset's
        (``odofuse.io.nmea``); None: the dataset's own.
    nmea_t0_unix_s : the UTC time (s since the Unix epoch) of the dataset's ``t_s = 0``;
        None: the dataset's own (``Sequence.t0_unix_s``).
    nmea_on_bad_sentence : ``"error"`` (a malformed line stops the run, naming the file and
        line) or ``"skip"`` (it is left out and counted).
    """

    service: str = "SPS"
    accuracy_unit: str = "RMS"
    sigma_m: float | None = None
    vertical_factor: float = 1.5
    outages_s: tuple[tuple[float, float], ...] = ()
    error_model: str = "white"
    correlation_time_s: float = 30.0
    multipath_rate_hz: float = 0.0
    multipath_m: float = 3.0
    multipath_duration_s: float = 5.0
    simulate: bool | None = None
    nmea_path: str | None = None
    nmea_t0_unix_s: float | None = None
    nmea_on_bad_sentence: str = "error"

    def __post_init__(self) -> None:
        sigma_per_axis_m(self.service, self.accuracy_unit, self.sigma_m)  # validates
        check(self, "gps", error_model=one_of(*GPS_ERROR_MODELS),
              correlation_time_s=all_of(finite(), above(0)),
              multipath_duration_s=all_of(finite(), above(0)),
              multipath_rate_hz=all_of(finite(), at_least(0)),
              multipath_m=all_of(finite(), at_least(0)),
              vertical_factor=all_of(finite(), at_least(0)))
        windows = tuple((float(a), float(b)) for a, b in self.outages_s)
        for a, b in windows:
            require(bool(np.isfinite(a) and np.isfinite(b)) and b > a,
                    f"gps.outages_s: window ({a}, {b}) must have start < end")
        object.__setattr__(self, "outages_s", windows)
        check(self, "gps", nmea_on_bad_sentence=one_of(*_NMEA_BAD_POLICIES),
              nmea_t0_unix_s=optional(finite()))
        require(self.nmea_path is None or bool(str(self.nmea_path).strip()),
                "gps.nmea_path: empty (null uses the dataset's own fixes)")

    @property
    def sigma_horizontal_m(self) -> float:
        """Per-axis sigma (m) of east and north."""
        return sigma_per_axis_m(self.service, self.accuracy_unit, self.sigma_m)

    @property
    def sigma_enu_m(self) -> np.ndarray:
        """(3,) per-axis sigma (m) of east, north, up."""
        s = self.sigma_horizontal_m
        return np.array([s, s, s * self.vertical_factor])


def resolve_simulate(simulate: bool | None, dataset_kind: str, from_nmea: bool = False) -> bool:
    """Whether the error model is added to the fixes (``gps.simulate``).

    An explicit ``simulate`` wins. None: True for the fixes of the datasets in
    :data:`TRUTH_GRADE_DATASETS` (``dataset_kind``, e.g. ``"kitti_raw"``), False for any
    other dataset (a bag) and for an NMEA log (``from_nmea``): a real receiver's fixes.
    """
    if simulate is not None:
        return bool(simulate)
    return not from_nmea and dataset_kind in TRUTH_GRADE_DATASETS
