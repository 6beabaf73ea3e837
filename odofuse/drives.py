"""``odofuse-drives`` / ``python -m odofuse.drives``: one run per drive under a dataset root.

Every KITTI raw drive with OXTS (``dataset=kitti_raw``, the default) or every KITTI
odometry sequence with stereo images (``dataset=kitti_odometry``) under ``dataset.root``
becomes one job of a Hydra multirun (two at a time with the default joblib launcher, or on
a Ray cluster with ``hydra/launcher=ray_cluster``). The other arguments are ordinary
odofuse overrides, e.g.::

    odofuse-drives dataset.root=/data/kitti/raw sensors=imu_gps gps.sigma_m=1.5

The sweep folder gets the usual ``summary.*`` and the per-drive summary ``drives.csv`` /
``drives.md`` (one row per drive, then the median, the worst and the count worse than GPS
alone; see :func:`odofuse.report.sweep_report.drive_table`). A drive whose job fails on its
input (a truncated OXTS record, say) does not stop the others: its row says why, and the
command exits 2 once every drive has run.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["main", "drive_overrides"]


def drive_overrides(args: list[str]) -> list[str]:
    """The multirun arguments for ``args``: ``-m``, ``args`` and the drive sweep.

    Raises
    ------
    odofuse.errors.ConfigError
        When ``dataset.root`` is unset or holds no drive, or the dataset is synthetic.
    """
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from odofuse._resources import conf_dir
    from odofuse.data.loaders import list_odometry_sequences, list_raw_drives
    from odofuse.errors import ConfigError
    from odofuse.pipeline.config import register_configs

    args = [a for a in args if a not in ("-m", "--multirun")]
    if not any(a.startswith("dataset=") for a in args):
        args = ["dataset=kitti_raw", *args]
    swept = [a for a in args if a.startswith(("dataset.drive=", "dataset.sequence=",
                                              "dataset.date="))]
    if swept:
        raise ConfigError(f"{swept[0].partition('=')[0]}: odofuse-drives sweeps every drive "
                          "itself; leave it out")
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
        ds = OmegaConf.to_container(compose("config", overrides=args).dataset, resolve=False)
    name, root = ds["name"], ds.get("root")
    if name not in ("kitti_raw", "kitti_odometry"):
        raise ConfigError(f"dataset={name}: odofuse-drives runs kitti_raw or kitti_odometry")
    if not root or root == "???":
        raise ConfigError("dataset.root: give the folder that holds the drives")
    if name == "kitti_raw":
        key, drives = "dataset.drive", list_raw_drives(root)
    else:
        key, drives = "dataset.sequence", list_odometry_sequences(root)
    if not drives:
        from odofuse.io.listing import holds

        layout = ("<date>/<date>_drive_<drive>_sync/oxts" if name == "kitti_raw" else
                  "[dataset/]sequences/NN/image_0 and image_1")
        raise ConfigError(f"dataset.root: no {name} drive under {root} (looked for {layout}); "
                          f"{root} {holds(Path(root))}")
    return ["-m", *args, f"{key}={','.join(drives)}"]


def main(argv: list[str] | None = None) -> None:
    """Entry point: expand the drive list, then hand over to the odofuse Hydra app."""
    from odofuse.errors import OdofuseError

    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        print(__doc__)
        return
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from odofuse.pipeline.job_status import hydra_error_line, one_line

    try:
        sweep = drive_overrides(args)
    except OdofuseError as exc:
        print(f"odofuse-drives: error: {one_line(exc)}", file=sys.stderr)
        raise SystemExit(2) from exc
    except (HydraException, OmegaConfBaseException) as exc:
        print(f"odofuse-drives: error: {hydra_error_line(exc)}", file=sys.stderr)
        raise SystemExit(2) from exc
    from odofuse.__main__ import main as odofuse_main

    sys.argv = [sys.argv[0], *sweep]
    odofuse_main()


if __name__ == "__main__":
    main()
