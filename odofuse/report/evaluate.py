"""``mode=evaluate``: metrics of an estimated trajectory file against a reference file."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from odofuse.core.metrics import AlignMode, associate_by_time, ate, standard_metrics
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io.trajectory_files import read_kitti_trajectory, read_tum

__all__ = ["evaluate_files"]


def evaluate_files(
    estimate: Path,
    reference: Path,
    fmt: Literal["kitti", "tum"],
    align: AlignMode | str = "se3",
    max_diff_s: float = 0.01,
) -> dict[str, float]:
    """Every standard metric of ``estimate`` against ``reference``.

    KITTI files are associated by index (same number of poses required; world
    ``cam0_first``, y down); TUM files by timestamp within ``max_diff_s`` (world z up).
    ``align`` picks the alignment of the extra ``ate_<align>_*`` keys (``none``, ``origin``,
    ``se3``, ``sim3``); :func:`~odofuse.core.metrics.standard_metrics` keys are always there.
    """
    if align not in ("none", "origin", "se3", "sim3"):
        raise ConfigError(f"eval.align: {align!r} is not one of none, origin, se3, sim3")
    if fmt == "kitti":
        est, ref = read_kitti_trajectory(Path(estimate)), read_kitti_trajectory(Path(reference))
        if len(est) != len(ref):
            raise DataFormatError(
                f"{len(est)} poses but the reference {reference} has {len(ref)}"
                " (KITTI files are associated by index)",
                Path(estimate),
            )
    elif fmt == "tum":
        est, ref = associate_by_time(
            read_tum(Path(estimate)), read_tum(Path(reference)), max_diff_s=max_diff_s
        )
    else:
        raise ConfigError(f"eval.format: {fmt!r} is not one of kitti, tum")
    out = standard_metrics(est, ref)
    out.update(ate(est, ref, align))  # type: ignore[arg-type]
    return out
