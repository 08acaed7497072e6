"""The README's library example runs and gives the figure the README's Example 1 table shows."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_example_runs():
    block = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    ns: dict = {}
    exec(compile(block, "README.md", "exec"), ns)
    res = ns["res"]
    assert res.status == "completed"
    assert res.energy[-1, 0] == pytest.approx(80.27, rel=1e-3)  # the σ̄ = 100 row of the README table
