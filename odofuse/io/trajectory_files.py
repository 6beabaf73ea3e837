"""Trajectory files: KITTI poses (12 values a line) and TUM (``t x y z qx qy qz qw``).

Readers accept blank lines and ``#`` comment lines, values separated by spaces, tabs or
commas; any other malformed line raises :class:`~odofuse.errors.DataFormatError` naming
the file and the 1-based line number. Writers use the shortest text that round-trips every
double exactly (``repr``), so evo reads the same numbers back. A TUM file of a truth of
positions only opens with :data:`POSITIONS_ONLY_HEADER` (:func:`positions_only`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from odofuse.core.types import Trajectory
from odofuse.errors import DataFormatError, OdofuseError

__all__ = [
    "POSITIONS_ONLY_HEADER",
    "detect_trajectory_format",
    "positions_only",
    "kitti_poses_text",
    "tum_text",
    "read_kitti_poses",
    "write_kitti_poses",
    "read_kitti_trajectory",
    "read_tum",
    "write_tum",
]

_SPLIT = re.compile(r"[\s,]+")

POSITIONS_ONLY_HEADER = "# positions only: the orientation (identity here) is not known"
"""First line of the TUM file of a truth whose orientation is not known (a NavSatFix)."""


def positions_only(path: Path) -> bool:
    """Whether the trajectory file ``path`` opens with :data:`POSITIONS_ONLY_HEADER`."""
    with Path(path).open(encoding="utf-8", errors="replace") as fh:
        return fh.readline().rstrip("\r\n") == POSITIONS_ONLY_HEADER


def _read_rows(path: Path, n_values: int, what: str) -> tuple[np.ndarray, list[int]]:
    """Parse ``path`` into an (N, n_values) float array and the 1-based line numbers."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"cannot read {what} file: {exc}", path) from exc
    rows, lines = [], []
    for no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        tokens = _SPLIT.split(line)
        if len(tokens) != n_values:
            raise DataFormatError(
                f"{what} line has {len(tokens)} values, expected {n_values}", path, no
            )
        try:
            vals = [float(tok) for tok in tokens]
        except ValueError as exc:
            raise DataFormatError(f"non-numeric value in {what} line: {exc}", path, no) from exc
        if not all(np.isfinite(vals)):
            raise DataFormatError(f"non-finite value (NaN/inf) in {what} line", path, no)
        rows.append(vals)
        lines.append(no)
    if not rows:
        raise DataFormatError(f"no {what} rows in file", path)
    return np.asarray(rows, dtype=float), lines


_VALUES = {12: "kitti", 8: "tum"}


def detect_trajectory_format(path: Path) -> tuple[str, int]:
    """Which trajectory format ``path`` holds, from the values on its first data line.

    Returns
    -------
    ``("kitti", line)`` for 12 values a line, ``("tum", line)`` for 8, with the 1-based
    number of the line it was read from.

    Raises
    ------
    DataFormatError : the file cannot be read, holds no data line, or its first data line
        has another number of values (naming the file and line).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"cannot read trajectory file: {exc}", path) from exc
    for no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        n = len(_SPLIT.split(line))
        if n not in _VALUES:
            raise DataFormatError(
                f"line has {n} values: neither a KITTI pose file (12 values a line) nor TUM "
                "(8: t x y z qx qy qz qw)", path, no)
        return _VALUES[n], no
    raise DataFormatError("no trajectory rows in file", path)


def _fmt(x: float) -> str:
    return repr(float(x))


def read_kitti_poses(path: Path) -> np.ndarray:
    """Read a KITTI pose file.

    Parameters
    ----------
    path : text file, one pose a line: the first 3 rows of a 4x4 matrix, row-major
        (``poses/NN.txt`` holds ``T_cam0first_cam0``).

    Returns
    -------
    (N, 4, 4) poses (bottom row ``0 0 0 1``).
    """
    mat, _ = _read_rows(Path(path), 12, "KITTI pose")
    T = np.zeros((len(mat), 4, 4))
    T[:, :3, :] = mat.reshape(-1, 3, 4)
    T[:, 3, 3] = 1.0
    return T


def kitti_poses_text(T: np.ndarray) -> str:
    """(N, 4, 4) poses as KITTI text: 12 exact doubles a line, newline-terminated."""
    T = np.asarray(T, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise OdofuseError(f"kitti_poses_text: expected (N, 4, 4), got {T.shape}")
    return "".join(" ".join(_fmt(v) for v in row) + "\n" for row in T[:, :3, :].reshape(-1, 12))


def write_kitti_poses(path: Path, T: np.ndarray) -> None:
    """Write (N, 4, 4) poses as a KITTI pose file (see :func:`kitti_poses_text`)."""
    Path(path).write_text(kitti_poses_text(T))


def read_kitti_trajectory(
    path: Path,
    t_s: np.ndarray | None = None,
    dt_s: float = 0.1,
    world: str = "cam0_first",
    body: str = "cam0",
) -> Trajectory:
    """A KITTI pose file as a :class:`Trajectory`; times ``t_s`` or ``i * dt_s`` (10 Hz)."""
    T = read_kitti_poses(path)
    t = np.arange(len(T)) * dt_s if t_s is None else np.asarray(t_s, dtype=float)
    if len(t) != len(T):
        raise DataFormatError(f"{len(T)} poses but {len(t)} timestamps", Path(path))
    return Trajectory(t, T, world, body)


def read_tum(path: Path, world: str = "world", body: str = "body") -> Trajectory:
    """Read a TUM trajectory: ``t x y z qx qy qz qw`` (s, m, unit quaternion) a line.

    Quaternions are normalised; a zero quaternion or non-increasing timestamps raise
    :class:`DataFormatError` with the line number.
    """
    from scipy.spatial.transform import Rotation

    path = Path(path)
    mat, lines = _read_rows(path, 8, "TUM")
    q_xyzw = mat[:, 4:8]
    norm = np.linalg.norm(q_xyzw, axis=1)
    if np.any(norm < 1e-9):
        raise DataFormatError("zero quaternion", path, lines[int(np.argmax(norm < 1e-9))])
    bad_t = np.flatnonzero(np.diff(mat[:, 0]) <= 0)
    if len(bad_t):
        raise DataFormatError("timestamps not strictly increasing", path, lines[bad_t[0] + 1])
    T = np.zeros((len(mat), 4, 4))
    T[:, :3, :3] = Rotation.from_quat(q_xyzw / norm[:, None]).as_matrix()
    T[:, :3, 3] = mat[:, 1:4]
    T[:, 3, 3] = 1.0
    return Trajectory(mat[:, 0], T, world, body)


def tum_text(traj: Trajectory) -> str:
    """``traj`` as TUM text ``t x y z qx qy qz qw`` (exact doubles), newline-terminated."""
    from scipy.spatial.transform import Rotation
    q_xyzw = Rotation.from_matrix(traj.R_world_body).as_quat()
    mat = np.column_stack([traj.t_s, traj.p_world_m, q_xyzw])
    return "".join(" ".join(_fmt(v) for v in row) + "\n" for row in mat)


def write_tum(path: Path, traj: Trajectory) -> None:
    """Write ``traj`` as a TUM file (see :func:`tum_text`)."""
    Path(path).write_text(tum_text(traj))
