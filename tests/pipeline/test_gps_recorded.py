"""Real fixes in the pipeline: ``gps.simulate=false`` uses them as recorded, an NMEA log
stands in for the dataset's fixes (``gps.nmea_path``), and the GPS sigma comes from, in
order, the fixes' statement (``gps.sigma_m``), the ground truth, or the innovations."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from odofuse.errors import ConfigError, DataFormatError, MissingDataError
from odofuse.io.nmea import write_nmea
from odofuse.pipeline.app import execute
from odofuse.pipeline.steps.gps import gps_key_config
from tests.pipeline.conftest import compose_plain

IMU_GPS = ["sensors=imu_gps", "calibration=same_sequence"]  # a receiver log is this drive's


@pytest.fixture(scope="module")
def drive(shared_cache: Path) -> Any:
    """The tiny synthetic drive (its fixes are the truth)."""
    results, _ = execute(compose_plain(shared_cache, IMU_GPS), wanted=("dataset",))
    return results["dataset"]


def _run(out: Path, overrides: list[str]) -> dict[str, Any]:
    results, _ = execute(compose_plain(out, IMU_GPS + overrides), wanted=("metrics",))
    return results


def _nmea(path: Path, drive: Any, noise_m: float = 0.0, seed: int = 0) -> Path:
    """The drive's fixes (plus white horizontal noise) as a GGA/RMC log on the UTC clock."""
    from odofuse.core.geodesy import level_m_to_lla

    gps = drive.gps
    p = gps.p_enu_m + np.random.default_rng(seed).normal(0.0, noise_m, gps.p_enu_m.shape) * [
        1.0, 1.0, 0.0]
    write_nmea(path, drive.t0_unix_s + gps.t_s, level_m_to_lla(p, gps.lla_deg_deg_m[0]))
    return path


def test_simulate_false_uses_the_fixes_as_recorded(shared_cache: Path, drive: Any) -> None:
    """With ``gps.simulate=false`` the filters get the dataset's fixes unchanged and the GPS
    model's figures are theirs: the synthetic fixes are the truth, so its error after SE(3)
    alignment is the cam0 lever arm turned by the course-over-ground yaw (measured
    0.030 m), against 3.3 m with the SPS noise added by default; the sigma is the
    configured one, and the run records both."""
    res = _run(shared_cache, ["gps.simulate=false", "gps.sigma_m=0.7"])
    assert np.array_equal(res["gps"].fixes.p_enu_m, drive.gps.p_enu_m)
    assert np.array_equal(res["gps"].trajectory.p_world_m, drive.gps.p_enu_m)
    gps_info = res["metrics"]["info"]["gps"]
    assert gps_info["simulate"] is False and gps_info["sigma_source"] == "config"
    assert gps_info["sigma_m"] == 0.7 and res["calibration"].sigmas["gps"].position_m == 0.7
    assert res["metrics"]["models"]["gps"]["ate_se3_rmse_m"] < 0.04
    default = _run(shared_cache, [])["metrics"]
    assert default["info"]["gps"]["simulate"] is True
    assert default["models"]["gps"]["ate_se3_rmse_m"] > 1.0  # SPS noise added


def test_sigma_estimated_without_a_stated_or_measured_one(shared_cache: Path) -> None:
    """Recorded fixes stating no sigma, with no ground-truth calibration
    (``sigma=manufacturer``), get the sigma maximising the innovation log-likelihood; the
    fixes being the truth, it is the lower end of the search, said so."""
    res = _run(shared_cache, ["gps.simulate=false", "sigma=manufacturer"])
    info = res["metrics"]["info"]["gps"]
    assert info["sigma_source"] == "estimated (loglik)"
    assert info["estimate"]["at_bound"] and info["sigma_m"] == pytest.approx(0.3, rel=0.02)
    assert res["metrics"]["sigmas"]["gps"]["source"] == "estimated"
    # a ground-truth sigma of 0 (fixes == truth) is no sigma: estimated as well
    gt = _run(shared_cache, ["gps.simulate=false"])["metrics"]["info"]["gps"]
    assert gt["sigma_source"] == "estimated (loglik)"


def test_nmea_log_stands_in_for_the_fixes(shared_cache: Path, drive: Any,
                                          tmp_path: Path) -> None:
    """An NMEA log of the drive's own fixes gives them back on the drive's clock and in its
    level frame (1 mm, 5 ms); used as recorded by default, with the configured sigma."""
    log = _nmea(tmp_path / "same.nmea", drive)
    res = _run(shared_cache, [f"gps.nmea_path={log}", "gps.sigma_m=1.0"])
    fixes = res["gps"].fixes
    assert len(fixes) == len(drive.gps)
    assert np.max(np.abs(fixes.t_s - drive.gps.t_s)) < 0.005 + 1e-6
    assert np.max(np.abs(fixes.p_enu_m - drive.gps.p_enu_m)) < 1e-3
    info = res["metrics"]["info"]["gps"]
    assert info["source"] == "nmea" and info["simulate"] is False
    assert info["nmea"]["counts"]["gga"] == len(drive.gps)


def test_nmea_fixes_calibrated_against_ground_truth(shared_cache: Path, drive: Any,
                                                    tmp_path: Path) -> None:
    """Recorded fixes with no stated sigma take the horizontal RMS of their error against the
    truth (``sigma=ground_truth``): white noise of 1.5 m east and north, none up, gives the
    per-axis horizontal 1.5 m (measured 1.493 m on these 60 fixes; the up axis is not
    pooled in)."""
    log = _nmea(tmp_path / "noisy.nmea", drive, noise_m=1.5, seed=4)
    res = _run(shared_cache, [f"gps.nmea_path={log}"])
    info = res["metrics"]["info"]["gps"]
    assert info["sigma_source"] == "ground_truth"
    assert info["sigma_m"] == pytest.approx(1.5, rel=0.01)


def test_nmea_on_the_wrong_clock_or_missing(shared_cache: Path, drive: Any,
                                            tmp_path: Path) -> None:
    """Fixes outside the drive's time span are an error naming the key to fix; a missing
    log is an error naming the file; its content is part of the gps step's key."""
    log = _nmea(tmp_path / "clock.nmea", drive)
    with pytest.raises(MissingDataError, match="gps.nmea_t0_unix_s"):
        _run(shared_cache, [f"gps.nmea_path={log}", "gps.sigma_m=1.0",
                            f"gps.nmea_t0_unix_s={drive.t0_unix_s + 3600.0}"])
    nowhere = tmp_path / "nowhere.nmea"
    with pytest.raises(ConfigError, match=r"gps.nmea_path: no NMEA log at .*nowhere\.nmea"):
        _run(shared_cache, [f"gps.nmea_path={nowhere}"])  # before any step runs
    with pytest.raises(DataFormatError, match=r"nowhere\.nmea"):
        gps_key_config({"gps": {"nmea_path": str(nowhere)}})
    with pytest.raises(ConfigError, match="gps.nmea_on_bad_sentence"):
        _run(shared_cache, [f"gps.nmea_path={log}", "gps.nmea_on_bad_sentence=drop"])
    # a receiver log belongs to the scored drive: calibrating on another one is refused
    # before any step runs (the synthetic datasets' default calibrates on the next seed)
    with pytest.raises(ConfigError, match=r"gps\.nmea_path=.*calibration=same_sequence"):
        execute(compose_plain(tmp_path / "other", ["sensors=imu_gps", f"gps.nmea_path={log}"]),
                wanted=("metrics",))
    assert not (tmp_path / "other" / "cache" / "gps").exists()
    sub = {"gps": {"nmea_path": str(log)}, "seed": 0}
    before = gps_key_config(sub)["nmea_sha256"]
    log.write_text(log.read_text().replace("GPGGA", "GNGGA", 1))
    assert gps_key_config(sub)["nmea_sha256"] != before
    assert "nmea_sha256" not in gps_key_config({"gps": {"nmea_path": None}})
