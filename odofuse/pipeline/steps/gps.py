"""The ``gps`` step: the fixes (simulated on a truth, or as recorded; NMEA logs) and their sigma."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.faults import (
    GpsFaults,
    apply_gps_faults,
)
from odofuse.core.gnss import (
    GpsParams,
    drop_fixes_at,
    gps_trajectory,
    recorded_gps,
    resolve_simulate,
    simulate_gps,
)
from odofuse.core.gnss_fixes import covariance_sigma_enu_m, fixes_in_level_frame, known_covariance
from odofuse.data.sequence import Sequence
from odofuse.errors import ConfigError, DataFormatError, MissingDataError
from odofuse.pipeline.artefacts import GpsTrack
from odofuse.pipeline.runner import StepContext
from odofuse.pipeline.schema import to_params
from odofuse.pipeline.steps._common import filled_records, log, step_rng

__all__ = ["gps_step", "gps_key_config"]


def gps_step(dataset: Sequence, cfg: Mapping[str, Any], ctx: StepContext) -> GpsTrack | None:
    """``gps``: the fixes the filters use. The dataset's, or an NMEA log's
    (``gps.nmea_path``); degraded to the configured service class where they are a truth
    (``gps.simulate``, by default for KITTI and the synthetic drives), else used as
    recorded. Outages and injected faults apply either way. None for a dataset without
    GPS (EuRoC), where the run has no gps sensor and the IMU starts from another source
    (both checked before the run)."""
    params = to_params(GpsParams, cfg["gps"])
    nmea: dict[str, Any] | None = None
    if params.nmea_path is not None:
        truth, nmea = _nmea_fixes(dataset, params)
    elif dataset.gps is None:
        return None
    else:
        truth = dataset.require_gps()
    simulate = resolve_simulate(params.simulate, dataset.name.split("/")[0], nmea is not None)
    if simulate:
        noisy = simulate_gps(truth, params, step_rng(cfg["seed"], "gps"))
    else:
        noisy = recorded_gps(truth, params)
    filled = filled_records(dataset) if nmea is None else np.zeros(len(dataset.t_s), bool)
    if filled.any():
        # a record the logger filled in is not a fix: the receiver had none to report
        noisy = drop_fixes_at(noisy, truth.t_s[filled])
    faults = to_params(GpsFaults, cfg["faults.gps"])
    noisy, jumped = apply_gps_faults(noisy, faults, float(dataset.t_s[0]),
                                     step_rng(cfg["seed"], "gps_faults"))
    if len(noisy) < 2:
        raise MissingDataError("gps: fewer than 2 fixes left after outages")
    removed = (f"{len(truth) - len(noisy)} fixes removed ({int(filled.sum())} of records the "
               f"logger filled in); {int(jumped.sum())} jumps")
    info: dict[str, Any] = {"simulate": simulate, "source": "dataset" if nmea is None
                            else "nmea"}
    if nmea is not None:
        info["nmea"] = nmea
    if simulate:
        detail = (f"{params.service} quoted in {params.accuracy_unit}: per-axis sigma "
                  f"{params.sigma_horizontal_m:.3f} m; {removed}")
        info["sigma_source"] = "simulated"
        return GpsTrack(noisy, gps_trajectory(noisy), params.sigma_enu_m, jumped, detail, info)
    sigma, info["sigma_source"], info["n_with_covariance"] = _recorded_sigma(noisy, params)
    stated = {"covariance": "the median of the fixes' stated covariances",
              "config": "gps.sigma_m", "unknown": "none stated"}[info["sigma_source"]]
    detail = (f"{info['source']} fixes used as recorded ({info['n_with_covariance']} with a "
              f"stated covariance); per-axis sigma {stated}"
              + ("" if np.isnan(sigma[0]) else f": {sigma[0]:.3f} m") + f"; {removed}")
    return GpsTrack(noisy, gps_trajectory(noisy), sigma, jumped, detail, info)


def _recorded_sigma(fixes: Any, params: GpsParams) -> tuple[np.ndarray, str, int]:
    """(3,) ENU sigma of recorded fixes (for those stating no covariance, and for the
    estimators that take one sigma), its source and how many fixes state a covariance:
    ``gps.sigma_m`` where given, else the median of the stated covariances, else unknown
    (NaN: from ground truth or the innovations, :func:`calibration_step`, :func:`fusion_step`)."""
    n_cov = int(known_covariance(fixes.cov_enu_m2).sum())
    if params.sigma_m is not None:
        return params.sigma_enu_m, "config", n_cov
    stated = covariance_sigma_enu_m(fixes.cov_enu_m2)
    if stated is not None:
        return stated, "covariance", n_cov
    return np.full(3, np.nan), "unknown", n_cov


def _nmea_fixes(dataset: Sequence, params: GpsParams) -> tuple[Any, dict[str, Any]]:
    """The fixes of the NMEA log ``gps.nmea_path`` on the dataset's clock and in its level
    frame (about the dataset's first fix; the log's first fix without one), those inside
    the drive's time span (half a frame either side), and a record of the reading."""
    from odofuse.io.nmea import read_nmea

    nmea = read_nmea(str(params.nmea_path), params.nmea_on_bad_sentence)
    t0 = params.nmea_t0_unix_s if params.nmea_t0_unix_s is not None else dataset.t0_unix_s
    if t0 is None:
        raise ConfigError(f"gps.nmea_t0_unix_s: {dataset.name} keeps no absolute time, so the "
                          f"fixes of {nmea.path} (UTC) cannot be put on its clock; give the UTC "
                          "time (s since the Unix epoch) of its first frame")
    t = nmea.t_unix_s - float(t0)
    t_s = np.asarray(dataset.t_s, float)
    half = 0.5 * float(np.median(np.diff(t_s))) if len(t_s) > 1 else 0.0
    inside = (t >= t_s[0] - half) & (t <= t_s[-1] + half)
    if inside.sum() < 2:
        raise MissingDataError(
            f"gps.nmea_path: {int(inside.sum())} of the {len(nmea)} fixes of {nmea.path} fall "
            f"inside the drive ({float(t0) + t_s[0]:.2f}-{float(t0) + t_s[-1]:.2f} s UTC; the "
            f"log covers {nmea.t_unix_s[0]:.2f}-{nmea.t_unix_s[-1]:.2f} s): check "
            "gps.nmea_t0_unix_s")
    own = dataset.gps is not None and len(dataset.gps) > 0
    origin = (dataset.gps.lla_deg_deg_m[0] if dataset.gps is not None and own
              else nmea.lla_deg_deg_m[inside][0])
    fixes = fixes_in_level_frame(t[inside], nmea.lla_deg_deg_m[inside], origin)
    record = {"path": nmea.path, "t0_unix_s": float(t0), "counts": dict(nmea.counts),
              "outside_drive": int((~inside).sum()), "bad_lines": list(nmea.bad_lines),
              "origin": "the dataset's first fix" if own else "the log's first fix"}
    log.info("gps: %s: %d fixes inside the drive, %d outside, %d without a fix, %d bad lines "
             "skipped", nmea.path, len(fixes), record["outside_drive"], nmea.counts["no_fix"],
             nmea.counts["bad"])
    return fixes, record


def gps_key_config(sub: Mapping[str, Any]) -> dict[str, Any]:
    """The gps step's key: its config, and the content (sha256) of the NMEA log
    ``gps.nmea_path`` when one is given (an edited log is a new key)."""
    import hashlib

    out = dict(sub)
    path = (sub.get("gps") or {}).get("nmea_path")
    if path:
        try:
            digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError as exc:
            raise DataFormatError(f"gps.nmea_path: cannot read the NMEA log: "
                                  f"{exc.strerror or exc}", path) from exc
        out["nmea_sha256"] = digest
    return out
