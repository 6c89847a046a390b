"""Markdown tables of the generated documents (docs/study.md): a number's cell and a table."""

from __future__ import annotations

import math


def _f(v, spec=".3f") -> str:
    """A number as a table cell (``–`` when missing or not finite)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, spec)


def _table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table of ``header`` and ``rows`` (cells already text)."""
    out = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)
