"""How far off the true gravity direction each initial state of the joint filter starts.

For each stereo drive of ``benchmarks/bench_fusion_drives.py`` it prints the angle between
the true and the estimated gravity direction in the IMU frame at the first frame (deg) for
the initial state of the models without GPS (accelerometer levelling and the GPS in-motion
alignment over ``imu.align_window_s``), and for the visual-inertial alignment
(``fusion.joint.vo.align_window_s``, :mod:`odofuse.fusion.vo_alignment`) over each window,
beside the tilt correction it applied and the speed it gives. The truth is the OXTS
attitude and velocity (KITTI) or the renderer's (synthetic).

    python experiments/vo_alignment_tilt.py [--drives ...] [--windows 2 3 5 8]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "experiments"))
from _vo_runs import add_drive_options, vo_runs  # noqa: E402


def gravity_error_deg(R_est: np.ndarray, R_true: np.ndarray) -> float:
    """Angle (deg) between the level frame's up axis seen in the IMU frame by two attitudes
    ``R_level_imu`` (3, 3)."""
    up = np.array([0.0, 0.0, 1.0])
    c = float(np.clip((R_est.T @ up) @ (R_true.T @ up), -1.0, 1.0))
    return float(np.degrees(np.arccos(c)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_drive_options(ap)
    ap.add_argument("--windows", type=float, nargs="+", default=[2.0, 3.0, 5.0, 8.0])
    args = ap.parse_args(argv)
    from odofuse.fusion.joint import JointParams, VoUpdate, initial_alignment
    from odofuse.pipeline.steps._common import level_truth_of
    from odofuse.pipeline.steps.fusion import fusion_inputs

    print("drive | initial state | frames | tilt correction deg (x, y) | speed m/s | "
          "gravity direction error deg")
    for drive, arts in vo_runs(args, ("vo", "dataset", "imu", "gps", "calibration")):
        ds = arts["dataset"]
        truth = level_truth_of(ds)
        if truth is None or arts.get("vo") is None:
            print(f"{drive.name} | no level truth or no VO")
            continue
        inputs = fusion_inputs(ds, arts["vo"], arts["imu"], arts["gps"], arts["calibration"],
                               False, False)
        R_true = truth.T_world_body[0, :3, :3]
        if ds.oxts is not None:
            print(f"{drive.name} | the truth | - | - | "
                  f"{np.linalg.norm(ds.oxts.v_enu_mps[0]):.2f} | 0")
        print(f"{drive.name} | IMU alone's (GPS) | - | - | "
              f"{np.linalg.norm(inputs.init.v_level_mps):.2f} | "
              f"{gravity_error_deg(inputs.init.R_level_imu, R_true):.3f}")
        for w in args.windows:
            al = initial_alignment(inputs, JointParams(vo=VoUpdate(align_window_s=w)),
                                   frozenset({"imu", "vision"}))
            tilt = np.degrees(al.tilt_rad)
            print(f"{drive.name} | VO over {w:g} s | {al.frames} | "
                  f"{tilt[0]:+.3f}, {tilt[1]:+.3f} | "
                  f"{np.linalg.norm(al.init.v_level_mps):.2f} | "
                  f"{gravity_error_deg(al.init.R_level_imu, R_true):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
