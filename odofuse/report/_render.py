"""Rendering helpers: Markdown/HTML tables, deterministic PNG bytes, a self-contained page."""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

# matplotlib is imported when a figure is made, not here: printing the tables of a run whose
# report is in the cache does not spend the second its import takes
if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["Table", "fmt_num", "new_figure", "figure_png", "html_page", "png_data_uri"]

_CSS = """
body { font-family: DejaVu Sans, Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1200px; color: #222; background: #fff; }
h1 { border-bottom: 3px solid #1f77b4; padding-bottom: .2em; }
h2 { color: #1f4e79; margin-top: 1.6em; }
div.tbl { overflow-x: auto; }
table { border-collapse: collapse; margin: .8em 0; font-size: 14px; }
th, td { border: 1px solid #bbb; padding: 4px 9px; text-align: right; }
th { background: #dde8f3; } td:first-child, th:first-child, td.l, th.l { text-align: left; }
tr:nth-child(even) td { background: #f4f7fa; }
caption { caption-side: top; font-weight: bold; text-align: left; padding: .3em 0; }
p.note { color: #555; font-size: 13px; }
figure { margin: 1em 0; } figcaption { color: #555; font-size: 13px; }
img { max-width: 100%; border: 1px solid #ddd; }
"""


def fmt_num(v: object) -> str:
    """A table cell: 4 significant digits, ``-`` for None/NaN, text unchanged."""
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(f):
        return "-"
    if f != 0 and (abs(f) >= 1e5 or abs(f) < 1e-3):
        return f"{f:.3e}"
    return f"{f:.4g}"


@dataclass(frozen=True)
class Table:
    """A titled table of already formatted cells."""

    title: str
    header: Sequence[str]
    rows: Sequence[Sequence[str]]
    note: str = ""
    anchor: str = field(default="")
    left: tuple[int, ...] = ()  # columns of text, aligned left (the first always is)

    def to_markdown(self) -> str:
        def esc(s: str) -> str:
            return str(s).replace("|", "\\|").replace("\n", " ")

        lines = [f"**{esc(self.title)}**", ""] if self.title else []
        lines.append("| " + " | ".join(esc(h) for h in self.header) + " |")
        lines.append("|" + "|".join(["---"] + ["---" if k in self.left else "---:"
                                               for k in range(1, len(self.header))]) + "|")
        lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in self.rows]
        if self.note:
            lines += ["", f"_{esc(self.note)}_"]
        return "\n".join(lines) + "\n"

    def to_html(self) -> str:
        e = html.escape
        out = ['<div class="tbl"><table>']
        if self.title:
            out.append(f"<caption>{e(self.title)}</caption>")
        def cls(k: int) -> str:
            return ' class="l"' if k in self.left else ""

        out.append("<tr>" + "".join(f"<th{cls(k)}>{e(str(h))}</th>"
                                    for k, h in enumerate(self.header)) + "</tr>")
        for row in self.rows:
            out.append("<tr>" + "".join(f"<td{cls(k)}>{e(str(c))}</td>"
                                        for k, c in enumerate(row)) + "</tr>")
        out.append("</table></div>")
        if self.note:
            out.append(f'<p class="note">{e(self.note)}</p>')
        return "\n".join(out)


@contextmanager
def new_figure(width_in: float = 8.0, height_in: float = 6.0) -> Iterator[Figure]:
    """A fresh :class:`Figure` (no pyplot state) under matplotlib's default style."""
    import matplotlib
    import matplotlib.style
    from matplotlib.figure import Figure

    with matplotlib.style.context("default"), matplotlib.rc_context({"figure.dpi": 100}):
        yield Figure(figsize=(width_in, height_in), dpi=100, layout="constrained")


def figure_png(fig: Figure) -> bytes:
    """PNG bytes of ``fig``, byte-for-byte reproducible (Agg, no Software/date metadata)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    return buf.getvalue()


def png_data_uri(png: bytes) -> str:
    """``data:image/png;base64,...`` for embedding in HTML."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def html_page(title: str, body: str) -> str:
    """A self-contained HTML5 page (inline CSS, no external resources)."""
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        f"<h1>{html.escape(title)}</h1>\n{body}\n</body>\n</html>\n"
    )
