"""A sweep over drives: ``drives.csv``, ``drives.md`` and the sweep page's per-drive view.

One row per drive and a column per sensor model (:func:`drive_table`); the Markdown table
and the page rank the drives by the fullest fused model, and the page's figure is the
fraction of drives under each error for the fused model, its causal track and GPS alone
(:func:`render_drive_page`).
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from odofuse.core.model_name import ModelName
from odofuse.fusion.models import CAUSAL
from odofuse.report._jobs import (
    DRIVE_KEYS,
    drive_key,
    fullest_model,
    job_key,
    split_failed,
    split_overrides,
)
from odofuse.report._render import Table, figure_png, fmt_num, new_figure, png_data_uri
from odofuse.report.run_report import write_files

__all__ = ["DRIVE_KEYS", "DrivePage", "drive_table", "plot_fraction_under_error",
           "ranked_drive_table", "render_drive_page", "write_drive_summary"]

DRIVE_METRIC = "position_rms_2d_m"
"""The figure a per-drive summary compares: 2-D position RMSE without alignment (m)."""
_AGGREGATES = ("median", "worst")


def _is_aggregate(label: object) -> bool:
    return str(label) in _AGGREGATES or str(label).startswith("worse than ")


def drive_table(table: pd.DataFrame, metric: str = DRIVE_METRIC,
                reference: str = "gps") -> pd.DataFrame | None:
    """One row per drive, a column per model, then the aggregate rows.

    Parameters
    ----------
    table : the long sweep table (``job``, override columns, ``model``, metrics), with a
        :data:`DRIVE_KEYS` column that varies between jobs.
    metric : the figure compared (default: 2-D position RMSE without alignment, m).
    reference : the single-sensor model the fused ones are compared with.

    Returns
    -------
    DataFrame indexed by drive with ``<model>`` (metric) and, when ``reference`` is present,
    ``<model>/<reference>`` (ratio) columns; the last three rows are ``median``, ``worst``
    (largest) and ``worse than <reference>`` (how many drives exceed ``reference``'s figure,
    for the models and ratios). A drive whose job failed has a row of its own before them,
    with the reason in an ``error`` column (only present when a job failed); the aggregates
    are over the drives that ran. When other overrides are swept too (``-m
    fusion=joint,ekf``) there is one such block per setting, named in a first column
    ``setting``. None when no drive column varies or ``metric`` is absent.
    """
    key = drive_key(table)
    if key is None or "model" not in table.columns or metric not in table.columns:
        return None
    swept, _ = split_overrides(table)
    others = [c for c in swept if c != key]
    if not others:
        return _drive_block(table, key, metric, reference)
    blocks = []
    labels = table[others].astype(str).agg(", ".join, axis=1) if len(others) > 1 else \
        table[others[0]].astype(str)
    names = [f"{c}=" for c in others]
    for label in dict.fromkeys(labels):
        block = _drive_block(table[labels == label], key, metric, reference)
        parts = str(label).split(", ") if len(others) > 1 else [str(label)]
        block.insert(0, "setting", ", ".join(n + v for n, v in zip(names, parts)))
        blocks.append(block)
    out = pd.concat(blocks)
    out.index.name = key
    return out


def _drive_block(table: pd.DataFrame, key: str, metric: str, reference: str) -> pd.DataFrame:
    """:func:`drive_table` of jobs that differ by drive only."""
    ok, failed = split_failed(table)
    if ok.empty:
        wide = pd.DataFrame(index=pd.Index([], name=key))
    else:
        wide = ok.pivot_table(index=key, columns="model", values=metric, aggfunc="first",
                              dropna=False)
        wide = wide[[m for m in dict.fromkeys(ok["model"].astype(str)) if m in wide.columns]]
    wide.index = wide.index.astype(str)
    wide.columns = [str(c) for c in wide.columns]
    fused = [m for m in wide.columns if m != reference
             and (n := ModelName.try_parse(m)) is not None and n.uses(reference)]
    for m in fused if reference in wide.columns else []:
        wide[f"{m}/{reference}"] = wide[m] / wide[reference]
    agg = {"median": wide.median(), "worst": wide.max()}
    if reference in wide.columns:
        worse = {c: float((wide[c] > wide[reference]).sum()) for c in wide.columns
                 if c != reference and not c.endswith(f"/{reference}")}
        worse.update({c: float((wide[c] > 1.0).sum()) for c in wide.columns
                      if c.endswith(f"/{reference}")})
        agg[f"worse than {reference}"] = pd.Series(worse, dtype=float)
    rows = pd.DataFrame(agg).T.reindex(columns=wide.columns)
    parts = [wide]
    if not failed.empty:
        lost = pd.DataFrame(index=failed[key].astype(str), columns=wide.columns, dtype=float)
        lost["error"] = failed["error"].astype(str).to_numpy()
        parts = [wide.assign(error=np.nan), lost]
        rows = rows.assign(error=np.nan)
    out = pd.concat([*parts, rows])
    out.index.name = key
    return out


def _model_columns(drives: pd.DataFrame) -> list[str]:
    return [c for c in drives.columns if c not in ("setting", "error") and "/" not in c]


def ranked_drive_table(drives: pd.DataFrame, model: str | None = None) -> pd.DataFrame:
    """:func:`drive_table` ranked for reading: in each setting the drives by ``model``
    (default: the fullest fused model; lower first, NaN last), then the failed drives, then
    the aggregate rows; columns: the ranking model, its causal track, the reference, their
    ratio, then the others."""
    chosen = model or fullest_model(_model_columns(drives))
    ref = next((c.split("/")[1] for c in drives.columns if c.startswith(f"{chosen}/")), "gps")
    first = [c for c in ("setting", chosen, chosen + CAUSAL, ref, f"{chosen}/{ref}")
             if c in drives.columns]
    cols = first + [c for c in drives.columns if c not in first]
    settings = drives["setting"] if "setting" in drives.columns else pd.Series(
        "", index=drives.index)
    blocks = []
    for setting in dict.fromkeys(settings):
        block = drives[(settings == setting).to_numpy()]
        agg = block[[_is_aggregate(i) for i in block.index]]
        rest = block[[not _is_aggregate(i) for i in block.index]]
        lost = rest["error"].notna() if "error" in rest.columns else pd.Series(
            False, index=rest.index)
        ran = rest[~lost.to_numpy()]
        if chosen in ran.columns:
            ran = ran.sort_values(chosen, na_position="last", kind="stable")
        blocks += [ran, rest[lost.to_numpy()], agg]
    return pd.concat(blocks)[cols]


def _cells(drives: pd.DataFrame, title: str = "", note: str = "") -> Table:
    """The table's cells: numbers to 4 digits, ``-`` for none; the text columns (``setting``,
    ``error``) as they are, empty for none, aligned left."""
    cols = [str(drives.index.name), *map(str, drives.columns)]
    text = {k + 1 for k, c in enumerate(drives.columns) if c in ("setting", "error")}

    def cell(k: int, v: object) -> str:
        if isinstance(v, str):
            return v
        if k in text:
            return ""
        return fmt_num(v) if isinstance(v, (int, float, np.floating)) and pd.notna(v) else "-"

    rows = [[str(i), *(cell(k + 1, v) for k, v in enumerate(r))]
            for i, r in zip(drives.index, drives.to_numpy(dtype=object))]
    return Table(title, cols, rows, note=note, left=tuple(sorted(text)))


def _n_drives(drives: pd.DataFrame) -> int:
    return len({i for i in drives.index if not _is_aggregate(i)})


def write_drive_summary(out_dir: Path, table: pd.DataFrame,
                        metric: str = DRIVE_METRIC) -> dict[str, Path]:
    """``drives.csv`` (drives in sweep order) and ``drives.md`` (ranked by the fullest fused
    model, :func:`ranked_drive_table`) of a sweep over drives (nothing otherwise)."""
    drives = drive_table(table, metric)
    if drives is None:
        return {}
    ranked = ranked_drive_table(drives)
    chosen = fullest_model(_model_columns(drives))
    md = (f"# Per drive: `{metric}`\n\n{_n_drives(drives)} drives, ranked by `{chosen}`; last "
          "rows: median, worst, and how many drives are worse than GPS alone (ratio columns: "
          f"how many exceed 1).\n\n{_cells(ranked).to_markdown()}\n")
    return write_files(out_dir, {"drives.csv": drives.to_csv().encode(),
                                 "drives.md": md.encode()})


# ------------------------------------------------------------------------------- page
def plot_fraction_under_error(curves: Mapping[str, np.ndarray], n_drives: int,
                              metric: str, styles: Mapping[str, dict] | None = None) -> bytes:
    """Fraction of the ``n_drives`` drives whose ``metric`` is at most x, one step curve
    per entry of ``curves`` (label -> per-drive values; NaN, a drive without the figure,
    counts as above every x)."""
    styles = styles or {}
    finite = np.concatenate([np.asarray(v, float)[np.isfinite(v)] for v in curves.values()]
                            or [np.array([])])
    with new_figure(9, 3.1) as fig:
        ax = fig.add_subplot()
        lo = float(finite[finite > 0].min()) if (finite > 0).any() else 1.0
        hi = float(finite.max()) if len(finite) else 1.0
        log = hi / lo > 20
        left = lo / 1.5 if log else 0.0
        for i, (label, values) in enumerate(curves.items()):
            v = np.sort(np.asarray(values, float)[np.isfinite(values)])
            if not len(v):
                continue
            x = np.concatenate([v[:1], v, [hi * (1.5 if log else 1.05)]])
            y = np.concatenate([[0.0], np.arange(1, len(v) + 1) / max(n_drives, 1),
                                [len(v) / max(n_drives, 1)]])
            ax.step(x, y, where="post", label=label,
                    **{"color": f"C{i % 10}", "linewidth": 1.8, **styles.get(label, {})})
        if log:
            from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

            ax.set_xscale("log")
            ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlim(left=left if log else 0.0)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(metric)
        ax.set_ylabel("fraction of drives")
        ax.grid(True, alpha=0.3)
        if curves:
            ax.legend(loc="best", fontsize=9)
        ax.set_title(f"Fraction of the {n_drives} drives with {metric} at most x")
        return figure_png(fig)


def _smoothed(table: pd.DataFrame, model: str) -> bool:
    if "n_smoother_passes" not in table.columns or "model" not in table.columns:
        return False
    return bool((table.loc[table["model"].astype(str) == model, "n_smoother_passes"] == 1).any())


def _curves(drives: pd.DataFrame, chosen: str, smoothed: bool
            ) -> tuple[dict[str, np.ndarray], dict[str, dict], int]:
    """Per setting: the fused model, its causal track and GPS alone (identical GPS curves
    drawn once)."""
    settings = drives["setting"] if "setting" in drives.columns else pd.Series(
        "", index=drives.index)
    curves: dict[str, np.ndarray] = {}
    styles: dict[str, dict] = {}
    n = 0
    fused = "fused, smoothed" if smoothed else "fused"
    kinds = ((chosen, fused if "_" in chosen else "alone", "-"),
             (chosen + CAUSAL, "causal", "--"), ("gps", "GPS alone", ":"))
    kinds = tuple(kind for i, kind in enumerate(kinds) if kind[0] not in
                  [k[0] for k in kinds[:i]])  # GPS ranks a GPS-only sweep: drawn once
    blocks = []
    for setting in dict.fromkeys(settings):
        block = drives[(settings == setting).to_numpy()]
        blocks.append((setting, block[[not _is_aggregate(i) for i in block.index]]))
    gps = [b["gps"].to_numpy(dtype=float) for _, b in blocks if "gps" in b.columns]
    one_gps = all(len(g) == len(gps[0]) and np.array_equal(g, gps[0], equal_nan=True)
                  for g in gps)
    for k, (setting, block) in enumerate(blocks):
        n = max(n, len(block))
        for col, what, line in kinds:
            if col not in block.columns or (col == "gps" and one_gps and k > 0):
                continue
            named = setting and not (col == "gps" and one_gps)
            label = f"{col} ({what})" + (f", {setting}" if named else "")
            curves[label] = block[col].to_numpy(dtype=float)
            styles[label] = {"linestyle": line, "color": "black" if col == "gps" and one_gps
                             else f"C{k % 10}"}
    return curves, styles, n


@dataclass(frozen=True)
class DrivePage:
    """The parts of a drive sweep's page (:func:`render_drive_page`)."""

    intro: str
    png: bytes
    caption: str
    table: Table

    def markdown(self, image: str, after: str = "") -> str:
        """The view in Markdown, linking the figure as ``image``; ``after``: a paragraph put
        under the table."""
        return (f"{self.intro}\n\n![fraction of drives under each error]({image})\n\n"
                f"_{self.caption}_\n\n{self.table.to_markdown()}\n{after}")

    def html(self, after: str = "") -> str:
        """The view in HTML, the figure embedded; ``after``: HTML put under the table."""
        e = html.escape
        return (f"<p>{e(self.intro).replace('`', '')}</p>\n"
                f'<figure><img alt="fraction of drives under each error" '
                f'src="{png_data_uri(self.png)}"><figcaption>{e(self.caption)}</figcaption>'
                f"</figure>\n{self.table.to_html()}\n{after}")


def render_drive_page(table: pd.DataFrame, rank_by: str | None = None,
                      model: str | None = None) -> DrivePage | None:
    """The per-drive view of a drive sweep: an intro, the fraction-under-error figure and
    the ranked per-drive table; None when ``table`` is no sweep over drives."""
    metric = rank_by or DRIVE_METRIC
    drives = drive_table(table, metric)
    if drives is None:
        return None
    chosen = model or fullest_model(_model_columns(drives))
    if chosen is None:
        return None
    ranked = ranked_drive_table(drives, chosen)
    smoothed = _smoothed(table, chosen)
    curves, styles, n = _curves(drives, chosen, smoothed)
    png = plot_fraction_under_error(curves, n, metric, styles)
    _, failed = split_failed(table)
    n_failed = len(set(job_key(failed)))
    what = f"`{chosen}`" + (" (fused" + (", smoothed)" if smoothed else ")")
                            if "_" in chosen else "")
    intro = (f"{n} drives, ranked by `{metric}` of {what}, lower is better"
             + (f"; {n_failed} failed (reason in the `error` column)" if n_failed else "")
             + ". " + _headline(drives, chosen, metric))
    shown = [f"{chosen}: the fused model" if "_" in chosen else f"{chosen} alone"]
    if chosen + CAUSAL in drives.columns:
        shown.append(f"{chosen}{CAUSAL}: its causal track (what an online system gets)")
    if "gps" in drives.columns and chosen != "gps":
        shown.append("gps: GPS alone")
    caption = ("; ".join(shown) + ". A drive without the figure (failed, no truth) counts as "
               "above every x.")
    ratio = next((c for c in ranked.columns if c.startswith(f"{chosen}/")), None)
    worse = any(str(i).startswith("worse than ") for i in ranked.index)
    note = ("Last rows: median, worst" + (", and how many drives are worse than GPS alone"
                                          if worse else "")
            + (f" ({ratio}: the fused figure over GPS alone's; its row counts the ratios "
               "above 1)" if ratio else "") + ". The same table is drives.md.")
    return DrivePage(intro, png, caption, _cells(ranked, f"Per drive: {metric}", note))


def _headline(drives: pd.DataFrame, chosen: str, metric: str) -> str:
    """``imu_gps is better than GPS alone on 7 of 8 drives; median 0.23 m (...)``."""
    if "setting" in drives.columns:
        return "One block of rows per setting."
    rows = drives[[not _is_aggregate(i) for i in drives.index]]
    parts = []
    if "gps" in rows.columns and chosen in rows.columns and chosen != "gps":
        both = rows[[chosen, "gps"]].dropna()
        better = int((both[chosen] < both["gps"]).sum())
        parts.append(f"`{chosen}` is better than GPS alone on {better} of {len(rows)} drives")
    unit = " m" if metric.endswith("_m") else ""
    med = [f"`{c}` {fmt_num(rows[c].median())}{unit}" for c in dict.fromkeys(
        (chosen, chosen + CAUSAL, "gps")) if c in rows.columns]
    if med:
        parts.append("median " + ", ".join(med))
    return "; ".join(parts) + "." if parts else ""
