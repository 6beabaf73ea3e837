"""NMEA 0183 logs of a GNSS receiver: GGA fixes on a UTC clock (read with ``pynmea2``).

:func:`read_nmea` reads a text log, one sentence a line, and returns the GGA fixes with
Unix times (:class:`NmeaLog`); :func:`write_nmea` writes GGA and RMC sentences that it
reads back (to 0.2 mm in position and 10 ms in time).

* Positions come from GGA: latitude and longitude (deg, WGS-84) and the ellipsoidal height
  ``altitude + geoid separation`` (GGA's altitude is above mean sea level; a missing
  separation counts as 0), the height ``sensor_msgs/NavSatFix`` and KITTI's OXTS state.
* GGA gives only the UTC time of day: the calendar date comes from the first RMC sentence
  with status ``A`` (a valid fix) and a date, and the times of day are unwrapped across
  midnight (a time of day more than 12 h before the previous GGA's is the next day). A log
  without such an RMC sentence is an error (its times cannot be put on a clock).
* A GGA with fix quality 0 (no fix) is dropped and counted (``counts["no_fix"]``); so is a
  GGA stamped with the same time as the previous kept fix (``counts["duplicate"]``: a
  multi-constellation receiver may send ``$GPGGA`` and ``$GNGGA`` for one epoch; the first
  is kept). Sentences other than GGA and RMC are ignored (``counts["other"]``).
* Malformed input: a line that is not a sentence, a missing or wrong checksum (a truncated
  line has none), a GGA or RMC whose fields cannot be read, or a fix stamped before the
  previous one. With ``on_bad="error"`` (the default) the first one raises
  :class:`~odofuse.errors.DataFormatError` naming the file and the 1-based line; with
  ``on_bad="skip"`` the line is left out and counted (``counts["bad"]``, the first few in
  ``bad_lines``). Blank lines are ignored.

HDOP and the number of satellites are kept per fix but give no sigma: turning HDOP into
metres needs a user-equivalent range error that the log does not state.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import cast

import numpy as np
import pynmea2

from odofuse.errors import ConfigError, DataFormatError

__all__ = ["NmeaLog", "NMEA_BAD_POLICIES", "read_nmea", "write_nmea", "gga_sentence",
           "rmc_sentence"]

#: Values of ``on_bad`` (config key ``gps.nmea_on_bad_sentence``).
NMEA_BAD_POLICIES: tuple[str, ...] = ("error", "skip")

_DAY_S = 86400.0
_N_BAD_KEPT = 20  # how many bad lines NmeaLog.bad_lines lists


@dataclass(frozen=True)
class NmeaLog:
    """The fixes of an NMEA log.

    Attributes
    ----------
    path : the file read.
    t_unix_s : (N,) UTC times of the fixes (s since the Unix epoch), strictly increasing.
    lla_deg_deg_m : (N, 3) latitude, longitude (deg, WGS-84), ellipsoidal height (m).
    quality : (N,) GGA fix quality (1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, ...; never 0).
    hdop : (N,) horizontal dilution of precision (NaN where the field is empty).
    n_satellites : (N,) satellites used (-1 where the field is empty).
    line : (N,) 1-based line of each fix in the file.
    counts : sentences read per outcome: ``gga`` (fixes kept), ``rmc``, ``other``,
        ``no_fix``, ``duplicate``, ``bad``.
    bad_lines : ``"line: reason"`` of the first bad lines skipped (``on_bad="skip"``).
    """

    path: str
    t_unix_s: np.ndarray
    lla_deg_deg_m: np.ndarray
    quality: np.ndarray
    hdop: np.ndarray
    n_satellites: np.ndarray
    line: np.ndarray
    counts: Mapping[str, int] = field(default_factory=dict)
    bad_lines: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.t_unix_s)


@dataclass(frozen=True)
class _Gga:
    line: int
    tod_s: float
    lla: tuple[float, float, float]
    quality: int
    hdop: float
    n_sats: int


class _Bad(ValueError):
    """A sentence that cannot be used (the reason is the message)."""


def _time_of_day_s(t: dt.time | None) -> float:
    if t is None:
        raise _Bad("no UTC time")
    return t.hour * 3600.0 + t.minute * 60.0 + t.second + t.microsecond * 1e-6


def _angle_deg(value: str, hemi: str, deg_digits: int, pos: str, neg: str, what: str) -> float:
    """``(d)ddmm.mmmm`` and its hemisphere letter -> signed degrees."""
    if len(value) < deg_digits + 2 or hemi not in (pos, neg):
        raise _Bad(f"bad {what} {value!r} {hemi!r}")
    try:
        deg, minutes = float(value[:deg_digits]), float(value[deg_digits:])
    except ValueError as exc:
        raise _Bad(f"bad {what} {value!r}") from exc
    limit = 90.0 if deg_digits == 2 else 180.0
    out = deg + minutes / 60.0
    if not (0.0 <= minutes < 60.0 and out <= limit):
        raise _Bad(f"{what} {value!r} out of range")
    return -out if hemi == neg else out


def _float(value: str, what: str, default: float | None = None) -> float:
    if value == "" and default is not None:
        return default
    try:
        out = float(value)
    except ValueError as exc:
        raise _Bad(f"bad {what} {value!r}") from exc
    if not np.isfinite(out):
        raise _Bad(f"bad {what} {value!r}")
    return out


def _gga(msg: pynmea2.GGA, line: int) -> tuple[float | None, _Gga | None]:
    """(UTC time of day, fix) of a GGA sentence; the fix is None for quality 0 (no fix),
    whose time may be empty too (a receiver before its first fix); _Bad if unreadable."""
    d = list(msg.data)
    if len(d) < 11:
        raise _Bad(f"GGA with {len(d)} fields (want at least 11)")
    try:
        quality = int(d[5])
    except ValueError as exc:
        raise _Bad(f"bad fix quality {d[5]!r}") from exc
    if quality == 0:
        return (None if msg.timestamp is None else _time_of_day_s(msg.timestamp)), None
    tod = _time_of_day_s(msg.timestamp)
    lat = _angle_deg(d[1], d[2], 2, "N", "S", "latitude")
    lon = _angle_deg(d[3], d[4], 3, "E", "W", "longitude")
    alt = _float(d[8], "altitude")
    sep = _float(d[10], "geoid separation", 0.0)
    n_sats = int(_float(d[6], "satellites", -1.0))
    return tod, _Gga(line, tod, (lat, lon, alt + sep), quality, _float(d[7], "HDOP", np.nan),
                     n_sats)


def _rmc_epoch(msg: pynmea2.RMC) -> float | None:
    """UTC time (s since the epoch) of a valid RMC sentence, None when void or undated."""
    if getattr(msg, "status", None) != "A":
        return None
    date = msg.datestamp
    if date is None:
        return None
    midnight = dt.datetime(date.year, date.month, date.day, tzinfo=dt.timezone.utc)
    return midnight.timestamp() + _time_of_day_s(msg.timestamp)


def _parse(text: str) -> pynmea2.NMEASentence:
    if not text.startswith(("$", "!")):
        raise _Bad("not an NMEA sentence (no leading '$')")
    try:
        return pynmea2.parse(text, check=True)
    except pynmea2.ChecksumError as exc:
        raise _Bad(f"checksum: {exc.args[0]}") from exc
    except (pynmea2.ParseError, ValueError, TypeError) as exc:
        reason = exc.args[0] if exc.args else exc
        raise _Bad(f"unreadable sentence: {reason}") from exc


def read_nmea(path: str | Path, on_bad: str = "error") -> NmeaLog:
    """The GGA fixes of an NMEA 0183 log, on the UTC clock (module docstring: the rules).

    Parameters
    ----------
    path : text file, one sentence a line (any talker: ``$GPGGA``, ``$GNGGA``, ...).
    on_bad : ``"error"`` (raise at the first malformed line) or ``"skip"`` (leave it out
        and count it).

    Raises
    ------
    DataFormatError : the file cannot be read, a malformed line (``on_bad="error"``; names
        the file and the line), no GGA fix, or no valid dated RMC sentence.
    ConfigError : unknown ``on_bad``.
    """
    if on_bad not in NMEA_BAD_POLICIES:
        raise ConfigError(f"gps.nmea_on_bad_sentence: {on_bad!r} is not one of "
                          f"{', '.join(NMEA_BAD_POLICIES)}")
    path = Path(path)
    try:
        text = path.read_text(encoding="ascii", errors="replace")
    except OSError as exc:
        raise DataFormatError(f"cannot read the NMEA log: {exc.strerror or exc}", path) from exc
    counts = dict.fromkeys(("gga", "rmc", "other", "no_fix", "duplicate", "bad"), 0)
    bad: list[str] = []
    ggas: list[_Gga | None] = []  # None: a no-fix GGA (its time still unwraps midnight)
    gga_lines: list[int] = []
    gga_tods: list[float] = []
    anchor: tuple[int, float] | None = None  # (line, UTC time) of the first valid RMC

    def reject(line: int, reason: str) -> None:
        if on_bad == "error":
            raise DataFormatError(f"{reason} (gps.nmea_on_bad_sentence=skip leaves such "
                                  "lines out)", path, line)
        counts["bad"] += 1
        if len(bad) < _N_BAD_KEPT:
            bad.append(f"{line}: {reason}")

    for i, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s:
            continue
        try:
            msg = _parse(s)
            kind = getattr(msg, "sentence_type", "")
            if kind == "GGA":
                tod, fix = _gga(msg, i)
            elif kind == "RMC":
                t_rmc = _rmc_epoch(msg)
        except _Bad as exc:
            reject(i, str(exc))
            continue
        if kind == "GGA":
            if fix is None:
                counts["no_fix"] += 1
            if tod is not None:
                ggas.append(fix)
                gga_lines.append(i)
                gga_tods.append(tod)
        elif kind == "RMC":
            counts["rmc"] += 1
            if anchor is None and t_rmc is not None:
                anchor = (i, t_rmc)
        else:
            counts["other"] += 1
    if not any(g is not None for g in ggas):
        raise DataFormatError(f"no GGA sentence with a fix (quality > 0) in the log "
                              f"({counts['no_fix']} without a fix)", path)
    if anchor is None:
        raise DataFormatError("no RMC sentence with status A and a date: the GGA times of day "
                              "cannot be put on a calendar", path)
    t_all = _unix_times(np.asarray(gga_tods), np.asarray(gga_lines), anchor)
    keep: list[int] = []
    for k, fix in enumerate(ggas):
        if fix is None:
            continue
        if keep and t_all[k] <= t_all[keep[-1]]:
            if t_all[k] == t_all[keep[-1]]:
                counts["duplicate"] += 1
            else:
                prev = cast(_Gga, ggas[keep[-1]])
                reject(fix.line, f"fix at {t_all[k]:.2f} s is before the previous fix "
                                 f"({t_all[keep[-1]]:.2f} s, line {prev.line})")
            continue
        keep.append(k)
    counts["gga"] = len(keep)
    fixes = [cast(_Gga, ggas[k]) for k in keep]
    return NmeaLog(
        str(path), t_all[keep], np.array([f.lla for f in fixes], float).reshape(-1, 3),
        np.array([f.quality for f in fixes], int), np.array([f.hdop for f in fixes], float),
        np.array([f.n_sats for f in fixes], int), np.array([f.line for f in fixes], int),
        MappingProxyType(counts), tuple(bad))


def _unix_times(tod_s: np.ndarray, lines: np.ndarray, anchor: tuple[int, float]) -> np.ndarray:
    """UTC times of GGA times of day ``tod_s`` (file order), unwrapped across midnight and
    dated by the RMC ``anchor`` = (line, UTC time): the GGA nearest it in the file is put
    within 12 h of it."""
    day = np.concatenate([[0.0], np.cumsum(np.diff(tod_s) < -_DAY_S / 2)])
    u = tod_s + _DAY_S * day
    line, t_anchor = anchor
    j = int(np.argmin(np.abs(lines - line)))
    midnight = np.floor(t_anchor / _DAY_S) * _DAY_S
    shift = np.round((t_anchor - (midnight + u[j])) / _DAY_S) * _DAY_S
    return midnight + shift + u


# ----------------------------------------------------------------------------- writing
def _utc(t_unix_s: float) -> tuple[dt.datetime, str]:
    """The UTC date-time of ``t_unix_s`` rounded to 10 ms, and its ``hhmmss.ss``."""
    cs = int(round(float(t_unix_s) * 100.0))
    when = dt.datetime.fromtimestamp(cs // 100, tz=dt.timezone.utc)
    return when, f"{when:%H%M%S}.{cs % 100:02d}"


def _dm(value_deg: float, deg_digits: int, pos: str, neg: str) -> tuple[str, str]:
    a = abs(float(value_deg))
    deg = int(a)
    minutes = round((a - deg) * 60.0, 7)
    if minutes >= 60.0:
        deg, minutes = deg + 1, 0.0
    return f"{deg:0{deg_digits}d}{minutes:010.7f}", pos if value_deg >= 0 else neg


def gga_sentence(t_unix_s: float, lla_deg_deg_m: np.ndarray, quality: int = 1,
                 hdop: float = 1.0, n_satellites: int = 8, geoid_sep_m: float = 0.0,
                 talker: str = "GP") -> str:
    """A GGA sentence (with its checksum) of one fix; the height written is the
    ellipsoidal height minus ``geoid_sep_m`` (above mean sea level), as GGA states it."""
    _, hms = _utc(t_unix_s)
    lat, lat_h = _dm(lla_deg_deg_m[0], 2, "N", "S")
    lon, lon_h = _dm(lla_deg_deg_m[1], 3, "E", "W")
    fields = (hms, lat, lat_h, lon, lon_h, str(int(quality)), f"{int(n_satellites):02d}",
              f"{hdop:.1f}", f"{float(lla_deg_deg_m[2]) - geoid_sep_m:.4f}", "M",
              f"{geoid_sep_m:.4f}", "M", "", "")
    return str(pynmea2.GGA(talker, "GGA", fields))


def rmc_sentence(t_unix_s: float, lla_deg_deg_m: np.ndarray, speed_knots: float = 0.0,
                 course_deg: float = 0.0, talker: str = "GP", valid: bool = True) -> str:
    """An RMC sentence (with its checksum) of one fix: time, status (``A``; ``V`` where not
    ``valid``), position, date."""
    when, hms = _utc(t_unix_s)
    lat, lat_h = _dm(lla_deg_deg_m[0], 2, "N", "S")
    lon, lon_h = _dm(lla_deg_deg_m[1], 3, "E", "W")
    fields = (hms, "A" if valid else "V", lat, lat_h, lon, lon_h, f"{speed_knots:.2f}",
              f"{course_deg:.2f}", f"{when:%d%m%y}", "", "")
    return str(pynmea2.RMC(talker, "RMC", fields))


def write_nmea(path: str | Path, t_unix_s: np.ndarray, lla_deg_deg_m: np.ndarray,
               quality: np.ndarray | None = None, rmc_every: int = 1) -> None:
    """Write a GGA (and, every ``rmc_every`` fixes, an RMC before it) per fix.

    Parameters
    ----------
    path : the log written. t_unix_s : (N,) UTC times (s; written to 10 ms).
    lla_deg_deg_m : (N, 3) latitude, longitude (deg), ellipsoidal height (m).
    quality : (N,) GGA fix qualities (default 1; an RMC before a quality 0 is void, ``V``).
    rmc_every : 0 writes no RMC.
    """
    t = np.asarray(t_unix_s, float)
    lla = np.asarray(lla_deg_deg_m, float).reshape(-1, 3)
    q = np.ones(len(t), int) if quality is None else np.asarray(quality, int)
    lines = []
    for k in range(len(t)):
        if rmc_every and k % rmc_every == 0:
            lines.append(rmc_sentence(t[k], lla[k], valid=bool(q[k] > 0)))
        lines.append(gga_sentence(t[k], lla[k], int(q[k])))
    Path(path).write_text("\r\n".join(lines) + "\r\n", encoding="ascii")
