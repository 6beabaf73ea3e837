"""The README's headline table: reference runs, their figures and the commands that give them.

Usage::

    python benchmarks/headline.py                   # run every reference, rewrite the table
    python benchmarks/headline.py --check           # run them, exit 1 if the README differs
    python benchmarks/headline.py --no-run          # re-render from the runs under --out

Each reference is one command (``python -m odofuse ...`` or a benchmark script) with the
figures read from what it writes (``metrics.json``, or the benchmark's ``--json``). The
table goes into ``README.md`` between ``<!-- headline:begin -->`` and
``<!-- headline:end -->``, each row with the exact command, ``$R`` standing for the data root
(``--data``, default ``../shared/data/kitti``). All runs share one cache (``--cache-dir``),
so a second pass reads every step from it. Only seeded, deterministic figures are listed
(no timings), so ``--check`` fails when a code change moves one.

The README's worked example (between ``<!-- example:begin -->`` and ``<!-- example:end -->``)
is the ``synthetic`` reference's figures as ``python -m odofuse sensors=vision_imu_gps``
prints them (4 significant digits), rendered and checked the same way.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
README = REPO / "README.md"
BEGIN, END = "<!-- headline:begin -->", "<!-- headline:end -->"
EXAMPLE = ("<!-- example:begin -->", "<!-- example:end -->")
EXAMPLE_MODELS = ("imu", "vision", "vision_imu", "gps", "vision_imu_gps", "vision_imu.causal",
                  "vision_imu_gps.causal")
EXAMPLE_KEYS = ("ate_rmse_m", "ate_se3_rmse_m", "rpe_trans_rmse_m", "kitti_t_err_pct",
                "drift_pct")
KITTI06 = ("dataset=kitti_odometry dataset.root=$R/odometry dataset.sequence=06 "
           "dataset.raw_root=$R/raw dataset.last=50")
RAW0020 = ("dataset=kitti_raw dataset.root=$R/raw dataset.date=2011_09_30 dataset.drive=0020 "
           "sensors=imu_gps gps.sigma_m=1.5")
RAW0039 = "dataset=kitti_raw dataset.root=$R/raw dataset.date=2011_09_26 dataset.drive=0039"
EVAL00 = ("mode=evaluate eval.estimate=$R/reference/KITTI_00_{}.txt "
          "eval.reference=$R/odometry/dataset/poses/00.txt")

Figures = Callable[[dict[str, Any]], str]


@dataclass(frozen=True)
class Reference:
    """One row: a name, what runs, the command (``odofuse`` overrides or a script), figures."""

    name: str
    what: str
    command: str
    figures: Figures
    script: bool = False  # ``command`` is ``python benchmarks/...``, not odofuse overrides


def _m(doc: dict[str, Any], model: str, key: str) -> float:
    value = doc["models"][model][key]
    if value is None:
        raise KeyError(f"{model}.{key} is null")
    return float(value)


def _f(x: float, unit: str = " m") -> str:
    return f"{x:.3f}{unit}"


def _with_causal(doc: dict[str, Any], model: str, key: str, unit: str = " m") -> str:
    return f"{_f(_m(doc, model, key), unit)} (causal {_f(_m(doc, model + '.causal', key), unit)})"


def _synthetic(d: dict[str, Any]) -> str:
    return (f"ATE: vision {_f(_m(d, 'vision', 'ate_rmse_m'))}, vision+IMU "
            f"{_with_causal(d, 'vision_imu', 'ate_rmse_m')}, GPS {_f(_m(d, 'gps', 'ate_rmse_m'))}"
            f", all three {_with_causal(d, 'vision_imu_gps', 'ate_rmse_m')}")


def _raw0020(d: dict[str, Any]) -> str:
    return (f"2-D RMSE: GPS {_f(_m(d, 'gps', 'ate_rmse_2d_m'))}, IMU+GPS "
            f"{_with_causal(d, 'imu_gps', 'ate_rmse_2d_m')}")


def _outage(d: dict[str, Any]) -> str:
    inside = _with_causal(d, "imu_gps", "fault_gps0_during_rmse_m")
    return f"IMU+GPS error inside the outage {inside}"


def _raw0039(d: dict[str, Any]) -> str:
    return (f"ATE: vision {_f(_m(d, 'vision', 'ate_rmse_m'))}, vision+IMU "
            f"{_with_causal(d, 'vision_imu', 'ate_rmse_m')}, GPS "
            f"{_f(_m(d, 'gps', 'ate_rmse_m'))}, all three "
            f"{_with_causal(d, 'vision_imu_gps', 'ate_rmse_m')}; KITTI t_err: vision "
            f"{_f(_m(d, 'vision', 'kitti_t_err_pct'), ' %')}, vision+IMU "
            f"{_f(_m(d, 'vision_imu', 'kitti_t_err_pct'), ' %')}")


def _common(d: dict[str, Any], models: list[tuple[str, str]]) -> str:
    return ", ".join(f"{label} {_f(_m(d, m, 'position_rms_common_m'))}" for label, m in models)


def _thesis06(d: dict[str, Any]) -> str:
    return "RMS over the common frames: " + _common(
        d, [("IMU", "imu"), ("vision", "vision"), ("IMU & vision", "vision_imu"),
            ("GPS", "gps"), ("all three", "vision_imu_gps")])


def _vio06(d: dict[str, Any]) -> str:
    return ("RMS over the common frames: "
            + _common(d, [("vision", "vision"), ("vision+IMU", "vision_imu")])
            + f" (causal {_f(_m(d, 'vision_imu.causal', 'position_rms_common_m'))})")


def _drives(d: dict[str, Any]) -> str:
    return (f"IMU+GPS 2-D RMSE median {_f(d['median_imu_gps_m'])} (GPS alone "
            f"{_f(d['median_gps_m'])}), worst ratio to GPS alone {d['worst_ratio']:.3f}, "
            f"{d['over_limit']} of {d['n']} drives above 0.5")


def _eval00(d: dict[str, Any]) -> str:
    (model,) = d["models"]
    return (f"KITTI t_err {_f(_m(d, model, 'kitti_t_err_pct'), ' %')}, r_err "
            f"{_f(_m(d, model, 'kitti_r_err_deg_per_100m'), ' deg/100 m')}, ATE SE(3) "
            f"{_f(_m(d, model, 'ate_se3_rmse_m'))}")


REFERENCES: tuple[Reference, ...] = (
    Reference("synthetic", "default synthetic drive (150 m, 300 frames), all sensors",
              "sensors=vision_imu_gps", _synthetic),
    Reference("raw0020", "raw drive 0020 (1104 OXTS records), IMU+GPS, GPS 1.5 m/axis",
              RAW0020, _raw0020),
    Reference("raw0020_outage", "same, GPS outage 40-60 s", RAW0020 + " gps.outages_s=[[40,60]]",
              _outage),
    Reference("raw0039", "raw drive 0039 (160 stereo frames, 115 m), all sensors",
              RAW0039 + " sensors=vision_imu_gps", _raw0039),
    Reference("thesis06", "KITTI 06 frames 0-50, thesis experiment (cascade, SIFT+SGBM, RTK GPS)",
              "experiment=thesis " + KITTI06, _thesis06),
    Reference("vio06", "KITTI 06 frames 0-50, vision+IMU, defaults",
              KITTI06 + " sensors=vision_imu", _vio06),
    Reference("drives", "every shared raw OXTS drive, IMU+GPS, GPS 1.5 m/axis",
              "benchmarks/bench_drives.py", _drives, script=True),
    Reference("orb00", "KITTI 00, ORB-SLAM2 reference trajectory", EVAL00.format("ORB"),
              _eval00),
    Reference("sptam00", "KITTI 00, S-PTAM reference trajectory", EVAL00.format("SPTAM"),
              _eval00),
)


def shown_command(ref: Reference) -> str:
    """The command as the README prints it."""
    return f"python {ref.command}" if ref.script else f"python -m odofuse {ref.command}"


def run(ref: Reference, data: Path, cache: Path, out: Path) -> Path:
    """Run one reference; the path of the JSON it wrote."""
    job = out / ref.name
    job.mkdir(parents=True, exist_ok=True)
    words = ref.command.replace("$R", str(data)).split()
    if ref.script:
        result = job / "summary.json"
        argv = [sys.executable, str(REPO / words[0]), *words[1:],
                "--cache-dir", str(cache), "--json", str(result)]
    else:
        result = job / "metrics.json"
        argv = [sys.executable, "-m", "odofuse", *words, f"hydra.run.dir={job}",
                f"paths.cache_dir={cache}", "runtime.progress=false"]
    result.unlink(missing_ok=True)
    with open(job / "log.txt", "w") as log:
        rc = subprocess.call(argv, stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    if rc != 0 or not result.is_file():
        raise SystemExit(f"headline: {ref.name} failed (exit {rc}); see {job / 'log.txt'}")
    return result


def table(docs: dict[str, dict[str, Any]]) -> str:
    """The markdown table of the references in ``docs`` (name -> JSON document)."""
    lines = ["| what | figures | command |", "|---|---|---|"]
    for ref in REFERENCES:
        if ref.name in docs:
            lines.append(f"| {ref.what} | {ref.figures(docs[ref.name])} | `{shown_command(ref)}` |")
    return "\n".join(lines)


def example_table(doc: dict[str, Any]) -> str:
    """The worked example: the synthetic reference's columns as the run prints them."""
    from odofuse.report._render import fmt_num

    lines = ["| model | " + " | ".join(EXAMPLE_KEYS) + " |",
             "|---|" + "---:|" * len(EXAMPLE_KEYS)]
    for model in EXAMPLE_MODELS:
        if model in doc["models"]:
            cells = (fmt_num(doc["models"][model].get(k)) for k in EXAMPLE_KEYS)
            lines.append(f"| {model} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def current_table(text: str, markers: tuple[str, str] = (BEGIN, END)) -> str:
    """The table between the markers of ``text``."""
    begin, end = markers
    if begin not in text or end not in text:
        raise SystemExit(f"headline: README.md lacks the markers {begin} / {end}")
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def replace_table(text: str, new: str, markers: tuple[str, str] = (BEGIN, END)) -> str:
    begin, end = markers
    head, rest = text.split(begin, 1)
    return f"{head}{begin}\n{new}\n{end}{rest.split(end, 1)[1]}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "kitti",
                    help="the folder holding odometry/, raw/ and reference/")
    ap.add_argument("--cache-dir", type=Path, default=REPO / "outputs" / "cache")
    ap.add_argument("--out", type=Path, default=REPO / "outputs" / "headline",
                    help="one folder per reference run")
    ap.add_argument("--only", action="append", choices=[r.name for r in REFERENCES],
                    help="run only these references (the others' rows come from --out)")
    ap.add_argument("--no-run", action="store_true", help="render from the runs under --out")
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md differs")
    args = ap.parse_args(argv)
    data, cache, out = (p.resolve() for p in (args.data, args.cache_dir, args.out))
    docs = {}
    for ref in REFERENCES:
        path = out / ref.name / ("summary.json" if ref.script else "metrics.json")
        if not args.no_run and (args.only is None or ref.name in args.only):
            print(f"headline: running {ref.name}", file=sys.stderr, flush=True)
            path = run(ref, data, cache, out)
        if path.is_file():
            docs[ref.name] = json.loads(path.read_text())
        else:
            print(f"headline: no run of {ref.name} under {out}: row left out", file=sys.stderr)
    blocks = [((BEGIN, END), table(docs))]
    if "synthetic" in docs:
        blocks.append((EXAMPLE, example_table(docs["synthetic"])))
    text = README.read_text()
    if args.check:
        differ = [new for markers, new in blocks if current_table(text, markers) != new]
        for new in differ:
            print("headline: README.md differs from the runs:\n" + new)
        if differ:
            return 1
        print("headline: README.md's tables match the runs")
        return 0
    for markers, new in blocks:
        current_table(text, markers)
        text = replace_table(text, new, markers)
    README.write_text(text)
    print("\n\n".join(new for _, new in blocks))
    return 0


if __name__ == "__main__":
    sys.exit(main())
