"""What a printed table must look like to a user: its block of lines found in a command's output, every column at
the same character positions on every line, units under the names."""

from __future__ import annotations

import re

CELL = re.compile(r"\S+(?: \S+)*")  # a cell: words with single spaces; two spaces or more end it


def table_block(text: str, first_name: str, n_rows: int) -> list[str]:
    """The lines of the table whose header starts with ``first_name``: the names, the units (if any), the rows."""
    lines = text.splitlines()
    starts = [i for i, line in enumerate(lines) if line.startswith(first_name + "  ")]  # the gap after the name
    assert starts, f"no table starting with {first_name!r} in:\n{text}"
    i = starts[0]
    has_units = i + 1 < len(lines) and lines[i + 1].strip().startswith("[")
    block = lines[i:i + 1 + has_units + n_rows]
    assert len(block) == 1 + has_units + n_rows, f"the table starting with {first_name!r} is cut short:\n{text}"
    return block


def spans(line: str) -> list[tuple[int, int]]:
    return [(m.start(), m.end()) for m in CELL.finditer(line)]


def assert_aligned(block: list[str]) -> list[list[str]]:
    """Every line as long as the header; the first column left-aligned, every other cell ending where its column's
    name ends (a unit may be blank, a row's cell never). Returns the rows' cells (units row left out)."""
    head = spans(block[0])
    ends = [e for _, e in head[1:]]
    rows = []
    for k, line in enumerate(block):
        assert len(line) == len(block[0]), f"line {k} is {len(line)} wide, the header {len(block[0])}:\n" + \
            "\n".join(block)
        cells = spans(line)
        label = cells.pop(0) if cells and cells[0][0] == 0 else None
        if label is not None:
            assert label[1] <= head[1][0] - 2, f"line {k}: its label runs into the next column:\n{line}"
        got = [e for _, e in cells]
        units = k == 1 and line.strip().startswith("[")
        if units:
            assert set(got) <= set(ends), f"a unit is out of its column:\n{block[0]}\n{line}"
        else:
            assert got == ends, f"line {k}: cells end at {got}, the columns at {ends}:\n" + "\n".join(block)
            if k:
                rows.append([line[a:b] for a, b in ([label] if label else []) + cells])
    return rows


def units_of(block: list[str]) -> dict[str, str]:
    """Column name → its unit (``[deg]``), read off the two header lines."""
    assert block[1].strip().startswith("["), "no units row under the names"
    units = {b: block[1][a:b] for a, b in spans(block[1])}
    return {block[0][a:b]: units.get(b, "") for a, b in spans(block[0])}
