"""The words of the paper scenarios' claims follow the numbers (scenarios/paper/report.py)."""

import pytest

from scenarios.paper.report import AGREE_TOL, Claim, ratio_range, relation, render_claims, trend


@pytest.mark.parametrize(("ratio", "word"), [(1.0, "agrees"), (1.09, "agrees"), (0.91, "agrees"), (1.11, "larger"),
                                             (938.0, "larger"), (0.89, "smaller"), (0.062, "smaller")])
def test_relation_follows_the_ratio_on_both_sides(ratio, word):
    assert AGREE_TOL == 0.10
    assert relation(ratio) == word


def test_ratio_range_names_the_factors_it_was_given():
    assert ratio_range([1 / 16.1, 1 / 17.7]) == "ours are 16.1-17.7 times smaller"
    assert ratio_range([2.0, 3.5]) == "ours are 2-3.5 times larger"
    assert ratio_range([0.95, 1.04]).startswith("ours agree within 10%")
    mixed = ratio_range([0.05, 1.0, 938.0])
    assert "1 agree" in mixed and "1 larger" in mixed and "1 smaller" in mixed


def test_trend_follows_the_windows():
    # the windows of max |w1| with varsigma_omega = 5, as a user reported them: they do shrink
    phrase, verdict = trend([0.058, 0.03, 0.02, 0.0115], ["a", "b", "c", "d"])
    assert verdict == "reproduced" and f"{0.058 / 0.0115:.3g} times" in phrase
    phrase, verdict = trend([7.3e-4, 8.5e-4, 7.0e-4, 7.5e-5], ["a", "b", "c", "d"])
    assert verdict == "partly" and "rises in b" in phrase and f"{7.3e-4 / 7.5e-5:.3g} times smaller" in phrase
    phrase, verdict = trend([0.5, 0.43, 0.82, 0.56], ["a", "b", "c", "d"])
    assert verdict == "NOT reproduced" and f"{0.56 / 0.5:.3g} times the first" in phrase


def test_paper_tables_keep_their_columns_aligned_with_large_and_missing_values():
    from scenarios.paper.ex1 import Example1Config, _ex1_table
    from scenarios.paper.ex2 import Example2Config, comparison_table
    from tests.aligned import assert_aligned, table_block

    m1 = {"x_T": None, "max_ratio": 0.667, "x_10": 9.4e-4, "u_0": -3.5, "u_max": 1e12, "energy": 793592.8,
          "theta_final": float("nan")}
    text = _ex1_table({"20": m1, "100": dict(m1, x_T=3.4e-3)}, Example1Config())
    rows = assert_aligned(table_block(text, "sigma_bar", 2))
    assert rows[0][1] == "-" and rows[0][7] == "1066" and rows[1][7] == "1422"
    m2 = {"e_T": -3.5e-4, "max_ratio": 4.68, "max_e_after_T": None, "max_e_15_20": 7.5e-5, "max_w1_15_20": 0.557,
          "u_0": 24898.5574, "u_max": 24898.557, "energy": 793592.8, "status": "funnel_breached"}
    text = comparison_table({"proposed": m2, "ablation-constant-rate": m2}, Example2Config())
    assert_aligned(table_block(text, "controller", 2))
    assert "[s]" in text.splitlines()[2]  # the units row: int u^2 dt in s


def test_claims_are_numbered_one_per_wrapped_line():
    claims = [Claim("p " * 80, "o " * 80, "reproduced"), Claim("short.", "short.", "holds by construction")]
    lines = render_claims(claims).splitlines()
    assert lines[0].startswith("(1) Paper: ") and all(len(line) <= 100 for line in lines)
    assert all(line.startswith("    ") for line in lines[1:-1])  # hanging indent
    assert lines[-1] == "(2) Paper: short. Ours: short. Verdict: holds by construction."
    with pytest.raises(ValueError, match="verdict"):
        Claim("a", "b", "yes")
