"""Issue 27's fusion checks over many draws of the GPS noise, and the heading GPS can give.

``bench_fusion_drives.py`` runs each drive with one draw of the simulated GPS noise
(``seed=0``), so each check of a GPS-fused model there is one draw. This benchmark runs
each drive ``--draws`` times, ``seed=1..K`` (the seed draws the GPS noise; the images, VO,
IMU and truth stay the same, so VO comes from the cache), and prints:

- per model, the mean and std over the draws of ATE, KITTI t_err, end heading error,
  3-sigma coverage and mean NEES (the models without GPS do not change with the draw);
- per check of ``benchmarks/fusion_checks.py``, in how many draws it passes, smoothed and
  causal, and how many draws put the causal coverage in [0.95, 0.999];
- **the heading floor**: the std of the heading of a track whose shape is exact, fitted to
  the drive's fixes (:func:`odofuse.core.gnss.heading_floor.rigid_fit_heading_sigma_rad`),
  the best heading any GPS-fused track can state there, and from the fixes of the first
  ``imu.align_window_s`` (5 s) alone: on a drive that moves from its first fix, the most
  a causal track's start knows (a 100 m segment that starts then is off by about that
  angle times 100 m; a drive that stands first starts later, ``init_state_gps_s``).
  Vision+IMU starts from the true first pose, so ``VIG<=VI heading`` asks an absolute
  track to be within vision+IMU's end heading error; the table gives the chance that even
  the exact-shaped track is (:func:`~odofuse.core.gnss.heading_floor.within_probability`).

    python benchmarks/bench_fusion_draws.py                          # 06, 0039, 0001: 10 draws
    python benchmarks/bench_fusion_draws.py --drives synthetic,synthetic_highway --draws 10
    python benchmarks/bench_fusion_draws.py --set fusion.joint.vo.bore_sigma_rad=0.0175

The drives and the cache are ``bench_fusion_drives.py``'s (``--cache``, default
``outputs/cache``).
"""

from __future__ import annotations

import json
import logging
import math
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import bench_fusion_drives as bfd  # noqa: E402  (the benchmarks folder, put on the path above)
import fusion_checks as fc  # noqa: E402

DEFAULT_DRIVES = "kitti06,raw0039,raw0001"
ROWS = tuple(m for m in bfd.MODELS if m != "gps")
"""The models of a drive's table (``bench_fusion_drives.py``'s but GPS alone), those a
drive lacks left out."""


def summary(values: Sequence[float | None]) -> tuple[float, float] | None:
    """(mean, std) of the finite ``values``, None where there is none."""
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return (float(np.mean(v)), float(np.std(v))) if v else None


def passes(runs: Sequence[Mapping[str, Any]], key: str) -> dict[str, str]:
    """Per check of ``runs[i][key]``: ``"k/n"``, the draws that pass of those that decide
    it (a check n/a in every draw is left out)."""
    out = {}
    for name in runs[0][key]:
        decided = [r[key][name] for r in runs if r[key][name] is not None]
        if decided:
            out[name] = f"{sum(1 for x in decided if x is True)}/{len(decided)}"
    return out


def drive_summary(runs: Sequence[Mapping[str, Any]], floor: Mapping[str, float]
                  ) -> dict[str, Any]:
    """One drive over its draws: per model and figure (mean, std), the checks' pass counts,
    and the floor with the chance that an exact-shaped track's heading is within
    vision+IMU's end heading error (which does not change with the draw)."""
    from odofuse.core.gnss.heading_floor import within_probability

    models = {m: {key: summary([r["models"].get(m, {}).get(key) for r in runs])
                  for _, key, _ in bfd.FIGURES}
              for m in ROWS if any(m in r["models"] for r in runs)}
    vi = summary([r["models"].get("vision_imu", {}).get("heading_end_error_deg")
                  for r in runs])
    sigma_deg = floor.get("heading_sigma_deg", float("nan"))
    chance = (within_probability(vi[0], sigma_deg) if vi is not None
              and math.isfinite(sigma_deg) else float("nan"))
    return {"models": models, "checks": passes(runs, "checks"),
            "checks_causal": passes(runs, "checks_causal"),
            "coverage": passes(runs, "coverage"),
            "floor": {**floor, "vision_imu_heading_deg": vi[0] if vi else float("nan"),
                      "exact_track_within_vision_imu": chance}}


def _mean_std(x: tuple[float, float] | None, digits: int) -> str:
    return "" if x is None else f"{x[0]:.{digits}f} ± {x[1]:.{digits}f}"


def report(results: Mapping[str, Mapping[str, Any]], draws: int, extra: list[str]) -> str:
    """Per drive its table over the draws; then the checks' pass counts; then the floor."""
    parts = [f"{draws} GPS noise draws per drive (seed=1..{draws}); overrides on every run: "
             f"{' '.join(extra) or 'none'}"]
    head = "| model | " + " | ".join(c for c, _, _ in bfd.FIGURES) + " |"
    for name, res in results.items():
        lines = [f"## {name}: mean ± std over the draws", "", head,
                 "|---|" + "---:|" * len(bfd.FIGURES)]
        for m, figs in res["models"].items():
            lines.append(f"| {m} | " + " | ".join(_mean_std(figs[key], d)
                                                    for _, key, d in bfd.FIGURES) + " |")
        parts.append("\n".join(lines))
    names = [c[0] for c in fc.CHECKS]
    for key, title in (("checks", "smoothed rows"), ("checks_causal", "causal rows")):
        lines = [f"## draws that pass each check ({title})", "",
                 "| drive | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
        for name, res in results.items():
            lines.append(f"| {name} | " + " | ".join(res[key].get(c, "n/a") for c in names)
                         + " |")
        parts.append("\n".join(lines))
    lo, hi = fc.COVERAGE_RANGE
    lines = [f"## draws whose causal coverage lies in [{lo}, {hi}]", "",
             "| drive | " + " | ".join(fc.COVERAGE_MODELS) + " |",
             "|---|" + "---:|" * len(fc.COVERAGE_MODELS)]
    for name, res in results.items():
        lines.append(f"| {name} | " + " | ".join(res["coverage"].get(m, "n/a")
                                                   for m in fc.COVERAGE_MODELS) + " |")
    parts.append("\n".join(lines))
    lines = ["## the heading GPS can give: an exactly shaped track fitted to the fixes", "",
             "| drive | fixes | GPS sigma m | heading std deg | from the first 5 s deg "
             "| vision+IMU end heading deg | P(exact track within it) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for name, res in results.items():
        f = res["floor"]
        if "n_fixes" not in f:
            continue
        lines.append(f"| {name} | {f['n_fixes']:.0f} | {f['gps_sigma_m']:.2f} | "
                     f"{f['heading_sigma_deg']:.3f} | {f['start_heading_sigma_deg']:.3f} | "
                     f"{f['vision_imu_heading_deg']:.3f} | "
                     f"{f['exact_track_within_vision_imu']:.2f} |")
    parts.append("\n".join(lines))
    return "\n\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    ap = bfd.run_arguments(__doc__.split("\n")[0], DEFAULT_DRIVES)
    ap.add_argument("--draws", type=int, default=10, help="GPS noise draws per drive")
    args = ap.parse_args(argv)
    wanted = bfd.wanted_drives(ap, args.drives)
    if args.draws < 1:
        ap.error(f"--draws: expected at least 1, got {args.draws}")
    if any(w.split("=", 1)[0] == "seed" for w in args.extra):
        ap.error("--set seed=...: the draws set the seed themselves")
    logging.getLogger("odofuse").setLevel(logging.WARNING)
    data, cache = args.data.resolve(), args.cache.resolve()
    results: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_fusion_draws_") as tmp:
        for drive in (d for d in bfd.DRIVES if d.name in wanted):
            runs = []
            for seed in range(1, args.draws + 1):
                print(f"bench_fusion_draws: {drive.name}, seed={seed}", file=sys.stderr,
                      flush=True)
                runs.append(bfd.run_drive(drive, data, cache, Path(tmp),
                                          [*args.extra, f"seed={seed}"], quick=False))
            results[drive.name] = drive_summary(runs, runs[0]["floor"])
    print(report(results, args.draws, args.extra))
    if args.json is not None:
        args.json.write_text(json.dumps(bfd.jsonable(
            {"overrides": args.extra, "draws": args.draws, "drives": results}), indent=1)
            + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
