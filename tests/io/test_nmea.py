"""The NMEA 0183 reader: GGA fixes on the UTC clock, and its policy for malformed lines."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pynmea2
import pytest

from odofuse.core.geodesy import lla_to_level_m
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io.nmea import gga_sentence, read_nmea, rmc_sentence, write_nmea

T0 = dt.datetime(2011, 9, 30, 12, 40, 0, tzinfo=dt.timezone.utc).timestamp()


def _drive(n: int = 120, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
    """10 Hz fixes along a curve near Karlsruhe (both hemispheres' signs tested elsewhere)."""
    rng = rng or np.random.default_rng(0)
    t = T0 + 0.1 * np.arange(n)
    lla = np.stack([49.0 + 1e-5 * np.arange(n) + rng.normal(0, 1e-7, n),
                    8.4 + 2e-5 * np.sin(0.05 * np.arange(n)),
                    115.0 + 0.01 * np.arange(n)], axis=1)
    return t, lla


def _sentence(talker: str, kind: str, fields: list[str]) -> str:
    """A sentence with a correct checksum, made by pynmea2 itself."""
    return str(getattr(pynmea2, kind)(talker, kind, tuple(fields)))


def test_round_trip_to_a_millimetre(tmp_path: Path) -> None:
    """Fixes written as GGA+RMC sentences read back to 1 mm (level frame) and 10 ms."""
    t, lla = _drive()
    path = tmp_path / "log.nmea"
    write_nmea(path, t, lla, rmc_every=10)
    log = read_nmea(path)
    assert len(log) == len(t) and log.counts["rmc"] == 12 and log.counts["bad"] == 0
    assert np.max(np.abs(log.t_unix_s - t)) < 0.005 + 1e-6
    d = lla_to_level_m(log.lla_deg_deg_m, lla[0]) - lla_to_level_m(lla, lla[0])
    assert np.max(np.abs(d)) < 1e-3
    assert np.all(log.quality == 1)


def test_southern_western_fixes_and_geoid_separation(tmp_path: Path) -> None:
    """S and W hemispheres give negative angles; the height is GGA's altitude plus the
    geoid separation (ellipsoidal), from sentences pynmea2 builds."""
    lines = [
        _sentence("GP", "RMC", ["235959.50", "A", "3351.6500000", "S", "15112.3000000", "W",
                                "10.0", "90.0", "311211", "", ""]),
        _sentence("GN", "GGA", ["235959.50", "3351.6500000", "S", "15112.3000000", "W", "2",
                                "09", "0.9", "20.5", "M", "-30.25", "M", "", ""]),
    ]
    (tmp_path / "rmc_only.nmea").write_text(lines[0] + "\n")
    with pytest.raises(DataFormatError, match=r"rmc_only\.nmea: no GGA"):
        read_nmea(tmp_path / "rmc_only.nmea")
    two = lines + [_sentence("GN", "GGA", ["000000.50", "3351.6600000", "S", "15112.3000000",
                                           "W", "2", "09", "0.9", "20.5", "M", "-30.25", "M",
                                           "", ""])]
    (tmp_path / "s.nmea").write_text("\n".join(two) + "\n")
    log = read_nmea(tmp_path / "s.nmea")
    assert np.allclose(log.lla_deg_deg_m[0], [-(33 + 51.65 / 60), -(151 + 12.3 / 60), -9.75])
    midnight = dt.datetime(2012, 1, 1, tzinfo=dt.timezone.utc).timestamp()
    # the second GGA is after midnight: the next day, 1 s later
    assert np.allclose(log.t_unix_s, [midnight - 0.5, midnight + 0.5])
    assert log.quality.tolist() == [2, 2] and log.n_satellites.tolist() == [9, 9]
    assert np.allclose(log.hdop, 0.9)


def test_no_fix_and_duplicates_are_dropped_and_counted(tmp_path: Path) -> None:
    """Quality 0 (even with an empty time) is dropped; a second GGA of the same epoch (GP
    then GN talker) is a duplicate; other sentences are ignored."""
    t, lla = _drive(3)
    lines = [_sentence("GP", "GGA", [""] * 5 + ["0", "00", "99.99", "", "", "", "", "", ""]),
             rmc_sentence(t[0], lla[0]), gga_sentence(t[0], lla[0]),
             gga_sentence(t[0], lla[0], talker="GN"),
             _sentence("GP", "GSA", ["A", "3"] + [""] * 15),
             gga_sentence(t[1], lla[1], quality=0), gga_sentence(t[2], lla[2], quality=4)]
    (tmp_path / "q.nmea").write_text("\n".join(lines) + "\n")
    log = read_nmea(tmp_path / "q.nmea")
    assert log.line.tolist() == [3, 7]
    assert log.quality.tolist() == [1, 4]
    assert {k: log.counts[k] for k in ("no_fix", "duplicate", "other", "gga")} == {
        "no_fix": 2, "duplicate": 1, "other": 1, "gga": 2}


BAD_HEMISPHERE = _sentence("GP", "GGA", ["124000.30", "4900.0018000", "N", "00824.0000000",
                                       "X", "1", "08", "1.0", "115.03", "M", "0.0", "M", "",
                                       ""])  # a correct checksum, an unknown hemisphere


def _log_with(tmp_path: Path, bad: str, at: int = 4) -> Path:
    t, lla = _drive(6)
    path = tmp_path / "bad.nmea"
    write_nmea(path, t, lla, rmc_every=0)
    lines = path.read_text().splitlines()
    lines.insert(0, rmc_sentence(t[0], lla[0]))
    lines.insert(at - 1, bad)
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(("bad", "reason"), [
    ("$GPGGA,124000.30,4900.0018000,N,00824.0000000,E,1,08,1.0,115.03,M,0.0,M,,*00",
     "checksum"),
    ("$GPGGA,124000.30,4900.00180", "checksum"),  # truncated: no checksum
    ("garbage from the serial line", "not an NMEA sentence"),
    (BAD_HEMISPHERE, "longitude"),
])
def test_malformed_line_is_an_error_naming_file_and_line(tmp_path: Path, bad: str,
                                                         reason: str) -> None:
    """A malformed line stops the reading with the file and the 1-based line; with
    ``on_bad="skip"`` it is left out and counted, and the good fixes are all read."""
    path = _log_with(tmp_path, bad)
    with pytest.raises(DataFormatError, match=rf"bad\.nmea:4: .*{reason}") as err:
        read_nmea(path)
    assert "gps.nmea_on_bad_sentence=skip" in str(err.value)
    log = read_nmea(path, on_bad="skip")
    assert len(log) == 6 and log.counts["bad"] == 1
    assert log.bad_lines[0].startswith("4: ")


def test_fix_before_the_previous_one_is_bad(tmp_path: Path) -> None:
    """A GGA stamped before the fix before it is a malformed line, not a new day."""
    t, lla = _drive(4)
    path = _log_with(tmp_path, gga_sentence(t[0] - 5.0, lla[0]), at=5)
    with pytest.raises(DataFormatError, match=r"bad\.nmea:5: .*before the previous fix"):
        read_nmea(path)
    assert len(read_nmea(path, on_bad="skip")) == 6


def test_log_without_a_dated_rmc_or_with_an_unknown_policy(tmp_path: Path) -> None:
    """Without a valid RMC the times of day have no date: an error naming the file."""
    t, lla = _drive(3)
    path = tmp_path / "nodate.nmea"
    write_nmea(path, t, lla, rmc_every=0)
    with pytest.raises(DataFormatError, match=r"nodate\.nmea: no RMC"):
        read_nmea(path)
    with pytest.raises(ConfigError, match="gps.nmea_on_bad_sentence"):
        read_nmea(path, on_bad="ignore")
    with pytest.raises(DataFormatError, match=r"missing\.nmea: cannot read"):
        read_nmea(tmp_path / "missing.nmea")
