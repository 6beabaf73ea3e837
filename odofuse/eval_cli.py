"""``odofuse-eval EST REF``: score a trajectory file against a reference, as evo_ape/evo_rpe.

The format (KITTI poses, 12 values a line; TUM, ``t x y z qx qy qz qw``) is detected from
the files. Prints ATE, RPE and the KITTI devkit errors in one table and writes every figure
to ``metrics.json`` in ``--out`` (default ``$ODOFUSE_OUTPUT_DIR`` or ``outputs``, then
``eval/<date>/<time>``), whose path it prints last. Input errors: one line, exit 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from datetime import datetime
from pathlib import Path

__all__ = ["main", "default_out_dir"]


def default_out_dir(now: datetime | None = None) -> Path:
    """``<output dir>/eval/<YYYY-mm-dd>/<HH-MM-SS>``, with ``-2``, ``-3``... if it exists."""
    now = now or datetime.now()
    base = Path(os.environ.get("ODOFUSE_OUTPUT_DIR") or "outputs") / "eval" / now.strftime(
        "%Y-%m-%d") / now.strftime("%H-%M-%S")
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{base.name}-{k}")
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="odofuse-eval",
        description="Score an estimated trajectory against a reference: ATE, RPE and the "
                    "KITTI devkit errors. KITTI files are paired by line, TUM files by "
                    "timestamp.")
    p.add_argument("estimate", type=Path, help="estimated trajectory (KITTI or TUM)")
    p.add_argument("reference", type=Path, help="reference trajectory, same format")
    p.add_argument("--align", choices=("none", "origin", "se3", "sim3"), default="se3",
                   help="alignment of the headline ATE (default se3; every alignment's "
                        "RMSE is in metrics.json)")
    p.add_argument("--format", choices=("auto", "kitti", "tum"), default="auto",
                   help="file format (default: detected from the files)")
    p.add_argument("--t_max_diff", type=float, default=0.01, metavar="S",
                   help="largest time difference (s) of a TUM pose pair (default 0.01, evo's)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="folder for metrics.json (default outputs/eval/<date>/<time>)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``odofuse-eval``; returns the exit status (0, 2 on an input error)."""
    args = _parser().parse_args(argv)
    from odofuse.errors import OdofuseError
    from odofuse.report.evaluate import evaluate_to_folder, evaluation_table

    if not args.t_max_diff >= 0.0:
        print(f"odofuse-eval: error: --t_max_diff must be >= 0, got {args.t_max_diff}",
              file=sys.stderr)
        return 2
    out_dir = args.out if args.out is not None else default_out_dir()
    try:
        figures, path = evaluate_to_folder(args.estimate, args.reference, out_dir,
                                           fmt=args.format, align=args.align,
                                           max_diff_s=args.t_max_diff, option="--format")
    except OdofuseError as exc:
        print(f"odofuse-eval: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("odofuse-eval: interrupted", file=sys.stderr)
        return 130
    print(evaluation_table(figures, args.align).to_markdown())
    print(f"metrics.json: {path.resolve()}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
