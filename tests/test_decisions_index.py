"""docs/decisions/README.md lists every decision record, each once, by its own title's
number."""

from __future__ import annotations

import re
from pathlib import Path

DECISIONS = Path(__file__).resolve().parents[1] / "docs" / "decisions"


def test_every_decision_record_is_in_the_index() -> None:
    records = sorted(p.name for p in DECISIONS.glob("[0-9][0-9][0-9][0-9]-*.md"))
    index = (DECISIONS / "README.md").read_text(encoding="utf-8")
    linked = re.findall(r"^\| \[(\d{4})\]\((\d{4}-[^)]+\.md)\) \|", index, flags=re.M)
    assert sorted(name for _, name in linked) == records
    for number, name in linked:
        assert name.startswith(number + "-")
        title = (DECISIONS / name).read_text(encoding="utf-8").splitlines()[0]
        assert title.startswith(f"# {number} "), f"{name}: title {title!r}"
