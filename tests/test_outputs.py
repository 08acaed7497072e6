"""docs/outputs.md, the legend table of scenarios/outputs.py and what the runs write: one and the same.

A real attitude run (the fast tests' slew: its compiled loop is the default one) writes a folder whose files,
arrays (with the npz's own ``_units`` legend) and metrics must each be in the document, with the legend's units,
and the document may list nothing such a run does not write. The other kinds of run are checked against the same
table: the paper examples by short runs, the open loop and the comparison by their metric functions.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from scenarios.outputs import ARRAYS, UNITS_ENTRY, legend

DOC = Path(__file__).resolve().parents[1] / "docs" / "outputs.md"
ARRAY_SECTIONS = {"attitude": "Arrays of an attitude run", "open-loop": "Arrays of an open-loop run",
                  "paper-ex1": "Arrays of paper-ex1", "paper-ex2": "Arrays of paper-ex2"}
METRIC_SECTIONS = {"attitude": "An attitude run", "open-loop": "An open-loop run", "paper-ex1": "paper-ex1:",
                   "paper-ex2": "paper-ex2:", "compare-montecarlo": "A comparison over dispersed samples: comparison"}
NESTED = ("targets", "timing", "max_abs_states")  # metrics that are dicts: documented key by key


# ----------------------------------------------------------------------------------------- the document
def _cells(line: str) -> list[str]:
    """The cells of a markdown table row (``\\|`` is a pipe inside a cell)."""
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def doc_tables() -> dict[str, list[dict[str, str]]]:
    """Every table of the document as rows {column: cell}, by the heading it stands under."""
    tables: dict[str, list[dict[str, str]]] = {}
    heading, header = "", None
    for line in DOC.read_text().splitlines():
        if line.startswith("#"):
            heading, header = line.lstrip("#").strip(), None
        elif line.startswith("|"):
            cells = _cells(line)
            if header is None:
                header = cells
            elif not set("".join(cells)) <= set("-: "):
                tables.setdefault(heading, []).append(dict(zip(header, cells, strict=True)))
        else:
            header = None
    return tables


def section(tables: dict, prefix: str) -> list[dict[str, str]]:
    found = [rows for heading, rows in tables.items() if heading.startswith(prefix)]
    assert len(found) == 1, f"docs/outputs.md: one table under a heading starting {prefix!r}, found {len(found)}"
    return found[0]


def names(cell: str) -> list[str]:
    """The names of a table's first cell (`a`, `b`)."""
    return re.findall(r"`([^`]+)`", cell)


def writes(row: dict[str, str], case: str | None) -> bool:
    by = row.get("written by", "all")
    return by == "all" or case in [c.strip() for c in by.split(",")]


def doc_arrays(kind: str, case: str | None) -> dict[str, dict[str, str]]:
    """The arrays the document lists for a run of ``kind`` with this controller (case), by name."""
    rows = [r for r in section(doc_tables(), ARRAY_SECTIONS[kind]) if writes(r, case)]
    out = {names(r["array"])[0]: r for r in rows}
    assert len(out) == len(rows), f"{kind}, {case}: an array listed twice"
    return out


def doc_metrics(kind: str, case: str | None = None) -> list[str]:
    return [n for r in section(doc_tables(), METRIC_SECTIONS[kind]) if writes(r, case) for n in names(r["metric"])]


def flat(metrics: dict) -> set[str]:
    """The metric names of summary.json → metrics, a nested one (targets, timing) as ``targets.NAME``."""
    return {f"{k}.{s}" if k in NESTED and isinstance(v, dict) else k for k, v in metrics.items()
            for s in (v if k in NESTED and isinstance(v, dict) else [None])}


def assert_documented(keys: set[str], documented: list[str], what: str) -> None:
    """Every key matches a documented name (``<a>`` is a placeholder), and every plain documented name is a key."""
    patterns = [re.compile(re.sub(r"<[^>]+>", r"[^_/]+", re.escape(n).replace(r"\<", "<").replace(r"\>", ">")))
                for n in documented]
    missing = sorted(k for k in keys if not any(p.fullmatch(k) for p in patterns))
    extra = sorted(n for n in documented if "<" not in n and n not in keys)
    assert not missing and not extra, f"{what}: not in docs/outputs.md: {missing}; documented but not written: {extra}"


# ----------------------------------------------------------------------------------------- an attitude run
@pytest.fixture(scope="module")
def slew_folder(tmp_path_factory) -> Path:
    from scenarios.cli import main

    out = tmp_path_factory.mktemp("outputs") / "slew"
    code = main(["run", "slew", "--set", "t_final=31.0", "--set", "control.period=0.05", "--no-record", "--quiet",
                 "--out", str(out)])
    assert code in (0, 1)
    return out


def _shape(symbolic: str, sizes: dict[str, int]) -> tuple[int, ...]:
    dims = symbolic.strip("()").replace(" ", "").split(",")
    return tuple(sizes[d] if d in sizes else int(d) for d in dims if d)


def test_every_array_of_a_run_is_in_the_legend_and_the_document_with_its_unit(slew_folder):
    with np.load(slew_folder / "timeseries.npz", allow_pickle=False) as z:
        entries = json.loads(z[UNITS_ENTRY][()])
        arrays = {k: z[k] for k in z.files if k != UNITS_ENTRY}
    assert set(entries) == set(arrays)  # the legend covers every array, and only them
    sizes = {"K": arrays["t"].size, "P": arrays["panel_angle"].shape[1], "W": arrays["wheel_speed"].shape[1]}
    for name, a in arrays.items():
        assert a.shape == _shape(entries[name]["shape"], sizes), (name, a.shape, entries[name]["shape"])
    documented = doc_arrays("attitude", "pptc")
    assert set(documented) == set(arrays), (sorted(set(arrays) - set(documented)),
                                            sorted(set(documented) - set(arrays)))
    for name, e in entries.items():
        row = documented[name]
        assert (row["unit"], row["frame"], row["shape"], row["meaning"]) == \
            (e["unit"], e["frame"], e["shape"], e["description"]), name


def test_every_metric_and_file_of_a_run_is_in_the_document(slew_folder):
    summary = json.loads((slew_folder / "summary.json").read_text())
    assert_documented(flat(summary["metrics"]), doc_metrics("attitude"), "slew metrics")
    for row in section(doc_tables(), "An attitude run"):
        assert row["unit"], row
    tables = doc_tables()
    files = [n for r in section(tables, "A run folder") for n in names(r["file"])]
    assert set(summary["files"]) <= set(files), summary["files"]
    keys = [n for r in section(tables, "summary.json of a run") for n in names(r["key"])]
    assert set(summary) <= set(keys), sorted(set(summary) - set(keys))
    assert "`_units`" in DOC.read_text()


# ----------------------------------------------------------------------------------------- the table itself
def test_the_document_shows_the_code_table():
    for kind, rows in ARRAYS.items():
        shown = [(names(r["array"])[0], r["shape"], r["unit"], r["frame"], r["written by"], r["meaning"])
                 for r in section(doc_tables(), ARRAY_SECTIONS[kind])]
        code = [(a.name, a.shape, a.unit, a.frame, ", ".join(a.written_by) or "all", a.description) for a in rows]
        assert shown == code, kind


@pytest.mark.parametrize("controller", ["pptc", "dsc", "ppc-exp", "mrp-feedback"])
def test_the_table_holds_exactly_the_loop_layouts(controller):
    """The attitude loop's series (the shared log, the truth layout, the navigation's and the controller's signals)
    are the table's arrays of that controller, with the layouts' shapes."""
    from scenarios.attitude import control
    from scenarios.attitude.loop import truth_layout

    signals = {"pptc": control._PPTC_SIGNALS, "dsc": control._DSC_SIGNALS, "ppc-exp": control._DSC_SIGNALS,
               "mrp-feedback": ()}[controller]
    sym = {5: "P", 7: "W"}  # a layout of 5 panels and 7 wheels names its sizes
    fields = [("t", ()), ("sigma_RN", (3,)), ("rho", (3,)), *truth_layout(5, 7).fields, *signals, ("sigma_BN", (3,))]
    want = {n: "(" + ", ".join(["K", *(sym.get(d, str(d)) if n.startswith(("panel", "wheel", "fdir")) else str(d)
                                     for d in shape)]) + ("," if not shape else "") + ")" for n, shape in fields}
    have = {a.name: a.shape for a in ARRAYS["attitude"] if a.writes(controller)}
    assert have == want
    units = legend("slew", want, controller)
    assert all(e["unit"] for e in units.values()), units


def test_the_open_loop_series_and_metrics_are_documented():
    from scenarios.attitude import open_loop

    assert {a.name for a in ARRAYS["open-loop"]} == {"t", *open_loop._SAMPLED, "H_N", "energy"}
    t = np.linspace(0.0, 10.0, 11)
    ts = {"t": t, "sigma_BN": np.full((11, 3), 0.1), "omega_BN_B": np.full((11, 3), 0.01),
          "panel_angle": np.zeros((11, 2)), "H_N": np.ones((11, 3)), "energy": np.linspace(1.0, 1.1, 11)}
    m = open_loop._metrics(ts, [[2.0, 1.0, 0.0, 0.0]], 10, 0.01, 0.5, False)  # a torque-free tail: every key
    assert_documented(set(m), doc_metrics("open-loop"), "open-loop metrics")


def test_the_paper_examples_series_and_metrics_are_documented():
    from scenarios.config import apply_overrides
    from scenarios.paper.ex1 import EX1
    from scenarios.paper.ex2 import EX2
    from scenarios.registry import RunContext

    ex1 = EX1.run(apply_overrides(EX1.config_type(), ["sigma_bars=[20.0]", "t_final=1.0"]), RunContext())
    ex2 = EX2.run(apply_overrides(EX2.config_type(), ['controllers=["proposed", "dsc"]', "t_final=5.0"]),
                  RunContext())
    for scenario, out, cases in (("paper-ex1", ex1, ["20"]), ("paper-ex2", ex2, ["proposed", "dsc"])):
        entries = legend(scenario, out.timeseries)
        assert all(e["unit"] for e in entries.values()), entries
        for case in cases:
            mine = {k.split("/", 1)[1] for k in out.timeseries if k.startswith(f"{case}/")}
            listed = {n.split("/", 1)[1] for n in doc_arrays(scenario, case) if "/" in n}
            assert mine == listed, (scenario, case, mine ^ listed)
            assert_documented(flat(out.metrics[case]), doc_metrics(scenario, case), f"{scenario} {case} metrics")
        assert {k for k in out.timeseries if "/" not in k} == {n for n in doc_arrays(scenario, None) if "/" not in n}


def test_the_comparison_statistics_are_documented():
    from scenarios.campaign.comparison import _controller_stats

    assert_documented({*_controller_stats([]), "pass_criteria"}, doc_metrics("compare-montecarlo"),
                      "comparison.json metrics")
