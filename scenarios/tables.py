"""Aligned text tables for the terminal: a row of names, a row of units, the rows, a legend.

Every column is as wide as its widest cell, so a large value (1e12), a non-finite one (nan) or a missing
one (None, shown as ``-``) never shifts the columns after it; a fixed-point format switches to exponent
notation past 1e5 so one outlier does not widen a whole column of seconds or newton-metres.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass

__all__ = ["Column", "cell", "render"]

GAP = "  "  # between columns: a cell holds at most single spaces, so two mark a column boundary
MAX_TEXT = 24  # a string where a number belongs (a hand-edited summary) is cut to this many characters


@dataclass(frozen=True)
class Column:
    """A column: its name, its unit (``""``: none, as for a label; ``"-"``: dimensionless) and the format spec
    of its numbers (``".3e"``, ``".2f"``, ``".4g"``; ``""`` for text, left-aligned)."""

    name: str
    unit: str = ""
    fmt: str = ""


def cell(value: object, fmt: str = "", cut: bool = True) -> str:
    """A value as a table cell: floats in ``fmt`` (no sign on a zero), integers exactly, ``-`` for None,
    ``yes``/``no`` for booleans, other values as their text on one line (cut to :data:`MAX_TEXT` characters unless
    ``cut`` is False: a row's label is never cut)."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int) and fmt:
        return str(value)  # a count or a seed: every digit
    if isinstance(value, float) and fmt:
        if not math.isfinite(value):
            return str(value)  # nan, inf, -inf
        if fmt.endswith("f") and abs(value) >= 1e5:
            return format(value, ".3e")  # keeps a column of seconds narrow whatever one value does
        return format(value + 0.0, fmt)  # -0.0 + 0.0 is 0.0
    text = " ".join(str(value).split())
    return text if len(text) <= MAX_TEXT or not cut else text[:MAX_TEXT - 1] + "…"


def render(columns: list[Column], rows: list[list[object]], legend: str = "", notes: list[str] | tuple = ()) -> str:
    """The table: names, ``[unit]`` row (left out when no column has a unit), one line per row (cells formatted by
    :func:`cell`), ``notes`` (free lines), then ``legend`` wrapped to the table's width.

    The first column is left-aligned (the row's label), the others right-aligned; every line of the table
    proper has the same length, so every column sits at the same character positions on every line.
    """
    cells = [[cell(v, c.fmt, cut=i > 0) for i, (v, c) in enumerate(zip(row, columns, strict=True))] for row in rows]
    names = [c.name for c in columns]
    units = [f"[{c.unit}]" if c.unit else "" for c in columns]
    widths = [max(len(x) for x in col) for col in zip(names, units, *cells, strict=True)]

    def line(items: list[str]) -> str:
        return GAP.join(x.ljust(w) if i == 0 else x.rjust(w) for i, (x, w) in enumerate(zip(items, widths,
                                                                                              strict=True)))

    lines = [line(names), *([line(units)] if any(units) else []), *(line(r) for r in cells), *notes]
    if legend:
        lines += _legend(legend, max(80, len(lines[0])))
    return "\n".join(lines)


def _legend(legend: str, width: int) -> list[str]:
    """The legend's items (separated by `` · ``) packed into lines of at most ``width``, an item never cut in two
    unless it is longer than a line."""
    lines, current = [], "legend:"
    for item in legend.split(" · "):
        if current not in ("legend:", " ") and len(current) + 3 + len(item) > width:
            lines.append(current)
            current = " "
        current += (" · " if current not in ("legend:", " ") else " ") + item
    lines.append(current)
    return [piece for text in lines for piece in textwrap.wrap(text, width, subsequent_indent="   ",
                                                               break_on_hyphens=False)]
