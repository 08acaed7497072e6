"""The shape of the code: imports go one way, no import cycles, rerun only in the recording code, MuJoCo only
where the spacecraft is simulated, and no function longer than a screen."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pptc", "sat_model", "scenarios")
SCREEN = 80  # lines of a function body, docstring included


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(path: Path) -> set[str]:
    """Every module a file imports, at module level or inside functions (both are dependencies)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = {f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in MODULES}
            found |= subs
            if len(subs) < len(node.names):  # names of the module itself, not only its submodules
                found.add(node.module)
    return found


def _project(name: str) -> str | None:
    """The project module an import names (the longest known prefix), else None."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in MODULES:
            return cand
    return None


GRAPH = {m: {p for i in _imports(path) if (p := _project(i)) and p != m} for m, path in MODULES.items()}


@pytest.mark.parametrize(("package", "forbidden"), [("pptc", ("sat_model", "scenarios")),
                                                    ("sat_model", ("pptc", "scenarios"))])
def test_imports_go_one_way(package, forbidden):
    for m, deps in GRAPH.items():
        if m.split(".")[0] == package:
            bad = sorted(d for d in deps if d.split(".")[0] in forbidden)
            assert not bad, f"{m} imports {bad}"


def test_no_import_cycles():
    """Tarjan's strongly connected components of the project's import graph: all of size one."""
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


@pytest.mark.parametrize(("library", "allowed"), [
    ("rerun", ("scenarios.recording",)),
    ("mujoco", ("sat_model", "scenarios.attitude.loop")),
])
def test_heavy_libraries_stay_where_they_are_used(library, allowed):
    for m, path in MODULES.items():
        if any(i == library or i.startswith(library + ".") for i in _imports(path)):
            assert any(m == a or m.startswith(a + ".") for a in allowed), f"{m} imports {library}"


def test_no_function_needs_more_than_a_screen():
    long = []
    for m, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > SCREEN:
                    long.append(f"{m}.{node.name}: {n} lines")
    assert not long, long


def test_a_paper_run_without_recording_imports_no_rerun_mujoco_or_scipy_integrate(tmp_path):
    """What a command does not use, it does not import (start-up time): rerun only to record, MuJoCo only for
    the spacecraft, scipy.integrate only for scipy's solvers (the compiled RK45 has the tableau written out)."""
    import subprocess
    import sys

    code = ("import sys; from scenarios.cli import main; "
            f"code = main(['run', 'paper-ex2', '--controller', 'proposed', '--no-record', '--quiet', "
            f"'--set', 't_final=1.0', '--out', {str(tmp_path / 'run')!r}]); "
            "print(code, *(m for m in ('rerun', 'mujoco', 'scipy.integrate') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.stdout.split() == ["0"], (out.stdout, out.stderr[-2000:])
