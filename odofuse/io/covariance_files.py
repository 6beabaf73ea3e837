"""Position covariance files: ``trajectories/<model>.cov.txt`` beside ``<model>.tum.txt``.

One line a frame: ``t_s c_xx c_xy c_xz c_yy c_yz c_zz``, the six unique entries of the
(3, 3) covariance (m^2) of the position in the TUM file of the same model, in the same
world and body frames. ``#`` lines are comments; the writer states the frames in one of
them, ``# frame world=<world> body=<body> relative_to_t_s=<t or none>`` (``relative_to_t_s``:
the covariance of a track anchored on a pose of its own is that of its position relative
to that pose). Values are separated by spaces, tabs or commas and written as the shortest
text that round-trips each double. A malformed line raises
:class:`~odofuse.errors.DataFormatError` naming the file and the 1-based line.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from odofuse.core.consistency import PositionCovariance
from odofuse.errors import DataFormatError, OdofuseError

__all__ = ["COV_COLUMNS", "covariance_text", "write_covariance", "read_covariance",
           "covariance_files"]

COV_COLUMNS = ("t_s", "c_xx_m2", "c_xy_m2", "c_xz_m2", "c_yy_m2", "c_yz_m2", "c_zz_m2")
"""The columns of a covariance line."""
_IU = np.triu_indices(3)  # xx xy xz yy yz zz
_SPLIT = re.compile(r"[\s,]+")
_FRAME = re.compile(r"^#\s*frame\s+world=(\S+)\s+body=(\S+)\s+relative_to_t_s=(\S+)\s*$")


def covariance_text(cov: PositionCovariance) -> str:
    """The file text of ``cov``; frames without a finite covariance are left out.

    Raises
    ------
    OdofuseError : a covariance that is not symmetric (beyond rounding).
    """
    C = cov.cov_m2
    if not np.allclose(C, np.swapaxes(C, -1, -2), rtol=1e-9, atol=1e-15, equal_nan=True):
        raise OdofuseError("covariance_text: covariances must be symmetric")
    rel = "none" if cov.anchor_t_s is None else repr(float(cov.anchor_t_s))
    lines = [f"# position covariance (m^2) of {cov.body} in {cov.world}, one line a frame: "
             + " ".join(COV_COLUMNS),
             f"# frame world={cov.world} body={cov.body} relative_to_t_s={rel}"]
    ok = np.all(np.isfinite(C.reshape(len(C), -1)), axis=1) & np.isfinite(cov.t_s)
    for t, c in zip(cov.t_s[ok], C[ok]):
        lines.append(" ".join(repr(float(v)) for v in (t, *c[_IU])))
    return "\n".join(lines) + "\n"


def write_covariance(path: Path, cov: PositionCovariance) -> None:
    """Write ``cov`` to ``path`` (:func:`covariance_text`)."""
    Path(path).write_text(covariance_text(cov))


def read_covariance(path: Path) -> PositionCovariance:
    """Read a covariance file (world and body ``"unknown"`` without a ``# frame`` line).

    Raises
    ------
    DataFormatError : unreadable file, no data line, a line without 7 values, a
        non-numeric or non-finite value, times not strictly increasing, or a covariance
        that is not positive semi-definite (naming the file and line).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"cannot read covariance file: {exc}", path) from exc
    world, body, anchor = "unknown", "unknown", None
    t_s: list[float] = []
    covs: list[np.ndarray] = []
    for no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = _FRAME.match(line)
            if m:
                world, body = m.group(1), m.group(2)
                try:
                    anchor = None if m.group(3) == "none" else float(m.group(3))
                except ValueError as exc:
                    raise DataFormatError(f"bad relative_to_t_s {m.group(3)!r}", path,
                                          no) from exc
            continue
        tokens = _SPLIT.split(line)
        if len(tokens) != len(COV_COLUMNS):
            raise DataFormatError(f"covariance line has {len(tokens)} values, expected "
                                  f"{len(COV_COLUMNS)} ({' '.join(COV_COLUMNS)})", path, no)
        try:
            vals = np.array([float(tok) for tok in tokens])
        except ValueError as exc:
            raise DataFormatError(f"non-numeric value in covariance line: {exc}", path,
                                  no) from exc
        if not np.all(np.isfinite(vals)):
            raise DataFormatError("non-finite value (NaN/inf) in covariance line", path, no)
        if t_s and vals[0] <= t_s[-1]:
            raise DataFormatError(f"time {vals[0]!r} not after the previous {t_s[-1]!r}",
                                  path, no)
        C = np.zeros((3, 3))
        C[_IU] = vals[1:]
        C = C + np.triu(C, 1).T
        lam = np.linalg.eigvalsh(C)
        if lam[0] < -1e-9 * max(lam[-1], 1e-300):
            raise DataFormatError("covariance is not positive semi-definite (smallest "
                                  f"eigenvalue {lam[0]:.3g} m^2)", path, no)
        t_s.append(float(vals[0]))
        covs.append(C)
    if not t_s:
        raise DataFormatError("no covariance rows in file", path)
    return PositionCovariance(np.array(t_s), np.stack(covs), world, body, anchor)


def covariance_files(covariances: Mapping[str, PositionCovariance]) -> dict[str, bytes]:
    """``trajectories/<model>.cov.txt`` for each model of a run (its run-folder files)."""
    return {f"trajectories/{model}.cov.txt": covariance_text(cov).encode()
            for model, cov in covariances.items()}
