"""The fusion checks of issue 27 on one drive's models (``metrics.json``'s ``models``), and
their tables, for ``benchmarks/bench_fusion_drives.py``.

- :data:`CHECKS` (item 1): each fused model no worse than the better of the sensors it fuses,
  on the smoothed rows and on the causal ones (``<model>.causal`` against the sensors alone
  and the other causal tracks).
- :data:`TARGETS` (item 1's figures on named drives): vision+IMU's t_err at most 0.85x
  vision's on drive 0039 and ``synthetic_long``, its end heading error within 2x IMU
  alone's on drive 0001, smoothed and causal.
- :data:`COVERAGE_RANGE` (item 5): the causal GPS-fused tracks' 3-sigma coverage, and what
  the drive's effective frames let the mean NEES say (:func:`nees_verdicts`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

CHECKS = (("VI<=min(V,I) ATE", "vision_imu", ("vision", "imu"), "ate_rmse_m"),
          ("VI<=min(V,I) t_err", "vision_imu", ("vision", "imu"), "kitti_t_err_pct"),
          ("VI<=min(V,I) heading", "vision_imu", ("vision", "imu"), "heading_end_error_deg"),
          ("VIG<=min(IG,G) ATE", "vision_imu_gps", ("imu_gps", "gps"), "ate_rmse_m"),
          ("VIG<=VI t_err", "vision_imu_gps", ("vision_imu",), "kitti_t_err_pct"),
          ("VIG<=VI heading", "vision_imu_gps", ("vision_imu",), "heading_end_error_deg"))
"""(column, model, the models it must not be worse than, figure)."""
FUSED = frozenset({"vision_imu", "imu_gps", "vision_imu_gps"})
"""The models that have a causal track (``<model>.causal``) beside the smoothed one."""
TARGETS = (("raw0039", "VI t_err <= 0.85 x vision", "vision_imu", "vision", "kitti_t_err_pct",
            0.85),
           ("synthetic_long", "VI t_err <= 0.85 x vision", "vision_imu", "vision",
            "kitti_t_err_pct", 0.85),
           ("raw0001", "VI heading <= 2 x IMU alone", "vision_imu", "imu",
            "heading_end_error_deg", 2.0))
"""(drive, target, model, the sensor it is measured against, figure, largest ratio)."""
COVERAGE_MODELS = ("imu_gps.causal", "vision_imu_gps.causal")
COVERAGE_RANGE = (0.95, 0.999)
"""Issue 27 item 5: the causal GPS-fused tracks' 3-sigma coverage lies in this range."""


def figure(models: Mapping[str, Mapping[str, Any]], model: str, key: str) -> float:
    """A model's figure, NaN where the model or the figure is missing (null)."""
    value = models.get(model, {}).get(key)
    return float("nan") if value is None else float(value)


def _track(model: str, causal: bool) -> str:
    """``model``'s causal track where it is fused and ``causal``, else ``model``."""
    return f"{model}.causal" if causal and model in FUSED else model


def checks(models: Mapping[str, Mapping[str, Any]], causal: bool = False
           ) -> dict[str, bool | None]:
    """Each check of :data:`CHECKS`: True (PASS), False (FAIL), None (a figure is missing).
    ``causal``: on the fused models' causal tracks (the sensors alone have one track)."""
    out: dict[str, bool | None] = {}
    for column, model, others, key in CHECKS:
        mine = figure(models, _track(model, causal), key)
        theirs = [figure(models, _track(o, causal), key) for o in others]
        if not all(math.isfinite(x) for x in (mine, *theirs)):
            out[column] = None
        else:
            out[column] = mine <= min(theirs)
    return out


def coverage_checks(models: Mapping[str, Mapping[str, Any]]) -> dict[str, bool | None]:
    """Each model of :data:`COVERAGE_MODELS`: whether its ``pos_3sigma_coverage`` lies in
    :data:`COVERAGE_RANGE` (None: no such figure)."""
    lo, hi = COVERAGE_RANGE
    out: dict[str, bool | None] = {}
    for model in COVERAGE_MODELS:
        c = figure(models, model, "pos_3sigma_coverage")
        out[model] = None if not math.isfinite(c) else lo <= c <= hi
    return out


def coverage_table(results: Mapping[str, Mapping[str, Any]]) -> str:
    """Each drive's causal coverage and its verdict, and the count in range."""
    lines = ["| drive | " + " | ".join(COVERAGE_MODELS) + " | in range |",
             "|---|" + "---|" * len(COVERAGE_MODELS) + "---:|"]
    n_in = n_all = 0
    for name, res in results.items():
        verdicts = res["coverage"]
        cells = [(f"{cell(figure(res['models'], m, 'pos_3sigma_coverage'), 3)} "
                  f"{verdict(v)}").strip() for m, v in verdicts.items()]
        good = sum(v is True for v in verdicts.values())
        known = sum(v is not None for v in verdicts.values())
        n_in, n_all = n_in + good, n_all + known
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {good}/{known} |")
    lines.append("| **all** | " + " | " * (len(COVERAGE_MODELS) - 1) + f" | {n_in}/{n_all} |")
    return "\n".join(lines)


def nees_verdicts(models: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """Each model of :data:`COVERAGE_MODELS`: what its mean NEES says over the independent
    frames the drive is worth (``nees_pos_n_eff``;
    :func:`odofuse.core.consistency_support.nees_verdict` at 95 %)."""
    from odofuse.core.consistency_support import nees_verdict

    return {m: nees_verdict(figure(models, m, "nees_pos_mean"),
                            figure(models, m, "nees_pos_n_eff")) for m in COVERAGE_MODELS}


def nees_table(results: Mapping[str, Mapping[str, Any]]) -> str:
    """What each drive can tell of the causal tracks' consistency: the mean NEES, the
    effective independent frames, the 95 % interval of a consistent filter's mean NEES over
    that many, the probability that a consistent filter shows a coverage of 1.000, and the
    verdict; then the count of each verdict."""
    from odofuse.core.consistency_support import (
        all_inside_probability,
        consistent_nees_interval,
    )

    lines = ["| drive | model | coverage | NEES mean | effective frames | consistent 95 % "
             "| P(1.000 if consistent) | verdict |", "|---|---|---:|---:|---:|---:|---:|---|"]
    counts: dict[str, int] = {}
    for name, res in results.items():
        for m, verdict in res["nees"].items():
            if verdict == "n/a":
                continue
            counts[verdict] = counts.get(verdict, 0) + 1
            n_eff = figure(res["models"], m, "nees_pos_n_eff")
            lo, hi = consistent_nees_interval(n_eff)
            lines.append(f"| {name} | {m} | "
                         f"{cell(figure(res['models'], m, 'pos_3sigma_coverage'), 3)} | "
                         f"{cell(figure(res['models'], m, 'nees_pos_mean'), 2)} | "
                         f"{n_eff:.1f} | {lo:.2f}-{hi:.2f} | "
                         f"{all_inside_probability(n_eff):.2f} | {verdict} |")
    lines.append("\n" + ", ".join(f"{v}: {counts.get(v, 0)}"
                                  for v in ("consistent", "overconfident", "too wide")))
    return "\n".join(lines)


def cell(x: float, digits: int) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else ""


def verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("PASS" if ok else "FAIL")


def checks_table(results: Mapping[str, Mapping[str, Any]], key: str = "checks") -> str:
    """The PASS/FAIL table of every drive (its ``key``: ``checks``, or ``checks_causal``),
    and the count of checks passed."""
    lines = ["| drive | " + " | ".join(c for c, *_ in CHECKS) + " | passed |",
             "|---|" + "---|" * len(CHECKS) + "---:|"]
    n_pass = n_applicable = 0
    for name, res in results.items():
        verdicts = list(res[key].values())
        passed = sum(v is True for v in verdicts)
        applicable = sum(v is not None for v in verdicts)
        n_pass, n_applicable = n_pass + passed, n_applicable + applicable
        lines.append(f"| {name} | " + " | ".join(verdict(v) for v in verdicts)
                     + f" | {passed}/{applicable} |")
    lines.append("| **all** | " + " | " * (len(CHECKS) - 1) + f" | {n_pass}/{n_applicable} |")
    return "\n".join(lines)


def target_checks(drive: str, models: Mapping[str, Mapping[str, Any]]
                  ) -> dict[str, dict[str, Any]]:
    """The :data:`TARGETS` of ``drive``, smoothed and causal: ``{"<target>": {"ratio": r,
    "pass": bool | None}, "<target> (causal)": ...}``; None and a NaN ratio where a figure
    is missing."""
    out: dict[str, dict[str, Any]] = {}
    for name, target, model, sensor, key, largest in TARGETS:
        if name != drive:
            continue
        for causal in (False, True):
            ratio = figure(models, _track(model, causal), key) / figure(models, sensor, key)
            ok = None if not math.isfinite(ratio) else ratio <= largest
            out[target + (" (causal)" if causal else "")] = {"ratio": ratio, "pass": ok}
    return out


def targets_table(results: Mapping[str, Mapping[str, Any]]) -> str:
    """Each drive's :data:`TARGETS`: the ratio and its verdict; then the count passed."""
    lines = ["| drive | target | ratio | verdict |", "|---|---|---:|---|"]
    n_pass = n_known = 0
    for name, res in results.items():
        for target, t in res.get("targets", {}).items():
            n_pass += t["pass"] is True
            n_known += t["pass"] is not None
            lines.append(f"| {name} | {target} | {cell(t['ratio'], 2)} | "
                         f"{verdict(t['pass'])} |")
    lines.append(f"| **all** | | | {n_pass}/{n_known} |")
    return "\n".join(lines)
