"""The fault stress families (``pptc compare NAME --stress wheel-failure|torque-drop|star-tracker-outage|
gyro-bias-step``): the ``dispersion.faults`` group (its own stream, its ranges, its refusals), the family files, and
the faults' statistics in a campaign's summary and in a comparison.

Draws only, and hand-made rows, but for one tiny comparison (2 samples of 31 s: about 10 s once compiled).
"""

import dataclasses
import hashlib
import json
import math
import tomllib

import numpy as np
import pytest

from pptc.status import Status
from scenarios.campaign import CampaignError, draw_sample, resolve_campaign
from scenarios.campaign.comparison import _controller_stats, comparison_table, family_file, plan_comparison
from scenarios.campaign.config import PASS_CRITERIA
from scenarios.campaign.statistics import fault_lines, fault_summary, summarize, summary_table
from scenarios.config import ConfigError
from scenarios.runfolder import jsonable

DEG_H = math.radians(1.0) / 3600.0  # rad/s per deg/h
DISPERSED = ['scenario.spacecraft.overrides=["disturbance.amplitude_B = [0.0, 0.0, 0.2]", '
             '"disturbance.frequency = 0.5"]',
             "dispersion.disturbance.amplitude_pct=50.0", "dispersion.disturbance.random_phase=true",
             "dispersion.sensors.gyro_bias=1e-5", "dispersion.initial.attitude_deg=0.1",
             "dispersion.initial.rate_deg_s=0.01", "dispersion.pulses.count=1", "dispersion.pulses.duration=[0.1, 0.4]"]
# Eight samples of each campaign, drawn at commit 16221e2, before dispersion.faults existed (drawn names in order,
# values, inertia scale, initial state; json keeps every float bit).
BEFORE = {
    ("slew", False): "00587a7ea6eb590d825e5d442eb84aa82d3cf3a70af611604dd02772b2b26abd",
    ("slew", True): "6ac688e1b51afa46db587312f5151cb43ba2ab4bb8c5d00c13413a7d7b566f87",
    ("slew-rw", False): "b27b4646307b88f9bae140033b5e0745abdb90d242aa95e15c2b9a9282de2f0d",
    ("track", False): "00587a7ea6eb590d825e5d442eb84aa82d3cf3a70af611604dd02772b2b26abd",
}
KINDS = {  # kind -> a scenario that can have it
    "wheel_off": "slew-rw", "torque_drop": "slew", "star_tracker_outage": "slew", "gyro_bias_step": "track"}


def campaign(name="slew", extra=(), samples=8):
    return resolve_campaign(name, None, list(extra), samples, None)


def fingerprint(c, indices) -> str:
    out = []
    for i in indices:
        s = draw_sample(c, i)
        out.append([list(s.drawn.items()), s.inertia_scale, s.initial_sigma_BN, s.initial_omega_BN_B])
    return hashlib.sha256(json.dumps(out).encode()).hexdigest()


# ----------------------------------------------------------------------------------------- the group's stream
@pytest.mark.parametrize("name, dispersed", list(BEFORE))
def test_with_the_group_off_every_draw_is_what_it_was_before_the_group(name, dispersed):
    extra = DISPERSED if dispersed else []
    assert fingerprint(campaign(name, extra), range(8)) == BEFORE[(name, dispersed)]
    # off is off whatever its ranges say
    ranges = ['dispersion.faults.kind="none"', "dispersion.faults.start=[1.0, 2.0]", "dispersion.faults.factor=[1, 1]"]
    assert fingerprint(campaign(name, [*extra, *ranges]), range(8)) == BEFORE[(name, dispersed)]
    assert all(draw_sample(campaign(name, extra), i).params.faults == () for i in range(8))


@pytest.mark.parametrize("kind", list(KINDS))
def test_switching_the_group_on_changes_no_other_draw(kind):
    name = KINDS[kind]
    extra = DISPERSED if name != "slew-rw" else []
    off, on = campaign(name, extra), campaign(name, [*extra, f'dispersion.faults.kind="{kind}"'])
    for i in range(20):
        a, b = draw_sample(off, i), draw_sample(on, i)
        others = {k: v for k, v in b.drawn.items() if not k.startswith("fault_")}
        assert others == a.drawn and list(others) == list(a.drawn)  # the same values, in the same order
        assert len(b.params.faults) == 1 and b.params.faults[0].kind == kind
        assert b.params == dataclasses.replace(a.params, faults=a.params.faults + b.params.faults)
        assert (b.inertia_scale, b.initial_sigma_BN, b.initial_omega_BN_B) == (
            a.inertia_scale, a.initial_sigma_BN, a.initial_omega_BN_B)


def test_the_fault_draw_is_per_sample_and_from_stream_7():
    c = campaign("slew", ['dispersion.faults.kind="torque_drop"', "dispersion.faults.start=[2.0, 9.0]",
                          "dispersion.faults.duration=[1.0, 3.0]", "dispersion.faults.factor=[0.2, 0.9]"], samples=3)
    many = dataclasses.replace(c, samples=500)  # sample i does not depend on the sample count
    for i in (0, 1, 2):
        s = draw_sample(c, i)
        assert s.drawn == draw_sample(c, i).drawn == draw_sample(many, i).drawn
        rng = np.random.default_rng(np.random.SeedSequence(c.seed, spawn_key=(i, 7)))
        start, duration, factor = rng.uniform(2.0, 9.0), rng.uniform(1.0, 3.0), rng.uniform(0.2, 0.9)
        f = s.params.faults[0]
        assert (f.start, f.end - f.start, f.factor) == pytest.approx((start, duration, factor), rel=0, abs=1e-12)
        assert (s.drawn["fault_start_s"], s.drawn["fault_duration_s"], s.drawn["fault_factor"]) == (
            start, duration, factor)
    other_seed = dataclasses.replace(c, seed=1)
    assert draw_sample(other_seed, 0).drawn["fault_start_s"] != draw_sample(c, 0).drawn["fault_start_s"]


def test_a_drawn_fault_is_added_to_the_spacecraft_files_own():
    own = 'scenario.spacecraft.overrides=["faults = [{kind = \\"star_tracker_outage\\", start = 50.0, end = 55.0}]"]'
    c = campaign("slew", [own, 'dispersion.faults.kind="gyro_bias_step"'])
    faults = draw_sample(c, 0).params.faults
    assert [f.kind for f in faults] == ["star_tracker_outage", "gyro_bias_step"] and faults[0].start == 50.0


# ----------------------------------------------------------------------------------------- the family files
def fault_draws(family, name, samples=300):
    c = resolve_campaign(name, str(family_file(family, name)), [], samples, None)
    draws = [draw_sample(c, i) for i in range(samples)]
    assert all(len(s.params.faults) == 1 for s in draws)
    return c, draws, [s.params.faults[0] for s in draws]


@pytest.mark.parametrize("family, names", [
    ("wheel-failure", ["slew-rw"]), ("torque-drop", ["slew", "slew-rw", "track"]),
    ("star-tracker-outage", ["slew", "slew3d", "slew-rw", "track"]),
    ("gyro-bias-step", ["slew", "slew3d", "slew-rw", "track"])])
def test_each_family_file_is_a_documented_campaign(family, names):
    for name in names:
        text = family_file(family, name).read_text()
        assert text.startswith(f'# Stress family "{family}"') and "docs/comparison.md" in text.splitlines()[0]
        tomllib.loads(text)


def test_the_wheel_failure_family_loses_a_random_wheel_during_the_slew():
    c, draws, faults = fault_draws("wheel-failure", "slew-rw")
    assert c.scenario.reference.duration == 25.0
    assert all(f.kind == "wheel_off" and 0.0 <= f.start <= 25.0 and math.isinf(f.end) for f in faults)
    wheels = np.bincount([f.wheel for f in faults], minlength=4)
    assert len(wheels) == 4 and wheels.min() >= 50  # uniform over the four: 75 each expected
    assert min(f.start for f in faults) < 2.0 and max(f.start for f in faults) > 23.0
    assert all(s.drawn["fault_wheel"] == f.wheel and s.drawn["fault_start_s"] == f.start
               for s, f in zip(draws, faults, strict=True))
    with pytest.raises(ConfigError, match=r"'wheel-failure' has no file for scenario 'slew' \(it has one for: slew-rw"):
        family_file("wheel-failure", "slew")


@pytest.mark.parametrize("name, latest", [("slew", 25.0), ("slew-rw", 25.0), ("track", 30.0)])
def test_the_torque_drop_family_falls_to_40_to_70_percent_for_5_to_20_s(name, latest):
    c, draws, faults = fault_draws("torque-drop", name)
    assert latest <= c.scenario.controller.T
    for s, f in zip(draws, faults, strict=True):
        assert f.kind == "torque_drop" and 0.4 <= f.factor <= 0.7 and 5.0 <= f.end - f.start <= 20.0
        assert 0.0 <= f.start <= latest
        assert s.drawn["fault_factor"] == f.factor and s.drawn["fault_start_s"] + s.drawn["fault_duration_s"] == f.end
    assert max(f.start for f in faults) > latest - 2.0 and max(f.factor for f in faults) > 0.68


@pytest.mark.parametrize("name", ["slew", "slew3d", "slew-rw", "track"])
def test_the_outage_family_lasts_20_to_120_s_and_the_run_sees_10_s_after_it(name):
    c, _, faults = fault_draws("star-tracker-outage", name)
    for f in faults:
        assert f.kind == "star_tracker_outage" and 0.0 <= f.start <= 40.0 and 20.0 <= f.end - f.start <= 120.0
    assert c.scenario.t_final >= 40.0 + 120.0 + 10.0


@pytest.mark.parametrize("name", ["slew", "slew3d", "slew-rw", "track"])
def test_the_bias_step_family_is_5_to_20_deg_h_on_a_random_axis_after_10_s(name):
    c, draws, faults = fault_draws("gyro-bias-step", name)
    bias = np.array([f.bias_B for f in faults])
    size = np.linalg.norm(bias, axis=1) / DEG_H
    assert size.min() >= 5.0 - 1e-9 and size.max() <= 20.0 + 1e-9
    assert all(f.kind == "gyro_bias_step" and 10.0 <= f.start <= c.scenario.t_final - 10.0 and math.isinf(f.end)
               for f in faults)
    axes = bias / np.linalg.norm(bias, axis=1)[:, None]
    assert np.abs(axes.mean(axis=0)).max() < 0.15  # uniform on the sphere: mean 0, each cos² 1/3
    assert np.allclose((axes**2).mean(axis=0), 1.0 / 3.0, atol=0.07)
    assert [draws[0].drawn[f"fault_bias_{a}_rad_s"] for a in "xyz"] == list(faults[0].bias_B)
    assert draws[0].drawn["fault_bias_deg_h"] == pytest.approx(size[0], rel=1e-12)


# ----------------------------------------------------------------------------------------- refusals
@pytest.mark.parametrize("override, words", [
    ("dispersion.faults.start=[20.0, 10.0]", ["dispersion.faults.start = [20.0, 10.0]", "min <= max"]),
    ("dispersion.faults.start=[-1.0, 10.0]", ["dispersion.faults.start = [-1.0, 10.0]", "0 <= min"]),
    ("dispersion.faults.duration=[5.0, 2.0]", ["dispersion.faults.duration = [5.0, 2.0]"]),
    ("dispersion.faults.duration=[0.0, 2.0]", ["dispersion.faults.duration = [0.0, 2.0]", "0 < min"]),
    ("dispersion.faults.factor=[0.0, 0.5]", ["dispersion.faults.factor = [0.0, 0.5]", "0 < min", "<= 1"]),
    ("dispersion.faults.factor=[-0.5, 0.5]", ["dispersion.faults.factor = [-0.5, 0.5]"]),
    ("dispersion.faults.factor=[0.5, 1.5]", ["dispersion.faults.factor = [0.5, 1.5]", "max <= 1"]),
    ("dispersion.faults.factor=[nan, 0.5]", ["dispersion.faults.factor = [nan, 0.5]", "finite"]),
    ("dispersion.faults.start=[0.0, inf]", ["dispersion.faults.start = [0.0, inf]", "finite"]),
    ("dispersion.faults.bias_deg_h=[-5.0, 20.0]", ["dispersion.faults.bias_deg_h = [-5.0, 20.0]"]),
    ("dispersion.faults.bias_deg_h=[5.0, nan]", ["dispersion.faults.bias_deg_h = [5.0, nan]"]),
    ('dispersion.faults.kind="wheel_stuck"', ["dispersion.faults.kind = 'wheel_stuck'", "not allowed", "wheel_off"]),
    ('dispersion.faults.kind="torque_drop"\ndispersion.faults.start=[10.0, 60.0]',
     ["dispersion.faults.start = [10.0, 60.0]", "torque_drop must start before scenario.t_final = 60 s"]),
])
def test_hostile_fault_groups_are_refused_naming_the_key_and_the_value(override, words):
    with pytest.raises(ConfigError) as exc:
        campaign("slew", override.split("\n"))
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_a_wheel_off_needs_wheels():
    c = campaign("slew", ['dispersion.faults.kind="wheel_off"'])
    with pytest.raises(CampaignError, match=r"dispersion.faults.kind = 'wheel_off' needs reaction wheels: the "
                                            r"spacecraft \(scenario.spacecraft.file = 'default_spacecraft.toml'\)"):
        draw_sample(c, 0)
    # a comparison refuses it before anything runs: the same reason for every controller is the input's
    with pytest.raises(ConfigError, match=r"dispersion.faults.kind = 'wheel_off' needs reaction wheels"):
        plan_comparison("slew", "nominal", None, ['dispersion.faults.kind="wheel_off"'], 2, None)


def test_a_drawn_wheel_fault_clashing_with_the_files_own_is_refused():
    seized = ", ".join(f'{{kind = \\"wheel_stuck\\", wheel = {k}, start = 0.0}}' for k in range(4))
    c = campaign("slew-rw", [f'scenario.spacecraft.overrides=["faults = [{seized}]"]',
                             'dispersion.faults.kind="wheel_off"'])
    with pytest.raises(CampaignError, match=r"dispersion.faults: sample 0 draws a fault the spacecraft's own faults "
                                            r"refuse: .*one fault per wheel at a time"):
        draw_sample(c, 0)


# ----------------------------------------------------------------------------------------- statistics
def fdir(faults=(), detections=(), missed=(), clipped=None, feasible_after=None):
    delays = [d["delay_s"] for d in detections if d["delay_s"] is not None]
    out = {"enabled": True, "wheel_faults": [{"wheel": w, "start_s": t} for w, t in faults],
           "detections": list(detections), "missed": list(missed),
           "false_alarms": sum(d["false_alarm"] for d in detections),
           "detection_delay_s": max(delays) if delays else None,
           "clipped_after_isolation_s": clipped if detections else None}
    if detections:
        out["feasible_after"] = feasible_after
    return out


def hit(wheel, delay):
    return {"wheel": wheel, "at_s": 10.0 + delay, "fault": "wheel_off", "delay_s": delay, "false_alarm": False}


def alarm(wheel):
    return {"wheel": wheel, "at_s": 3.0, "fault": None, "delay_s": None, "false_alarm": True}


def row(index, metrics, params=None):
    return {"index": index, "pass": True, "status": Status.COMPLETED, "message": "ok", "missed": [],
            "criteria": dict.fromkeys(PASS_CRITERIA, True), "params": params or {},
            "timing": {"batch_wall_s": 1.0, "batch_size": 1},
            "metrics": {"funnel_margin_min": 0.5, "max_pointing_error_after_T_deg": 1e-3, "sim_time_s": 60.0,
                        "peak_torque_Nm": 10.0, "peak_commanded_torque_Nm": 10.0, "saturated_time_s": 0.0,
                        "torque_total_variation": 100.0, **metrics}}


def wheel_rows():
    """Ten samples on four wheels, each with a drawn fault: 8 with a wheel fault (6 detected with delays 0.1..0.6 s,
    one missed, one whose wheel was isolated before its fault: a false alarm, not a detection), 2 whose fault was
    drawn after the end of their run (the detector was told of none; one false alarm)."""
    reports = [fdir([(k % 4, 10.0)], [hit(k % 4, 0.1 * (k + 1))], clipped=0.5 if k == 0 else 0.0,
                    feasible_after=k != 1) for k in range(6)]
    reports += [fdir([(2, 10.0)], missed=[{"wheel": 2, "asked_after_fault": False}]),
                fdir([(3, 10.0)], [alarm(3)], clipped=0.0, feasible_after=True),
                fdir(), fdir(detections=[alarm(1)], clipped=0.0, feasible_after=True)]
    know = [1.0, 0.995, 0.98, 0.999, 0.97, 1.0, 1.0, 1.0, 1.0, 1.0]
    return [row(i, {"fdir": f, "knowledge_within_3sigma": k}, {"fault_start_s": 10.0 if i < 8 else 70.0})
            for i, (f, k) in enumerate(zip(reports, know, strict=True))]


def test_the_fault_summary_counts_the_detector_on_hand_made_rows():
    s = fault_summary(wheel_rows())
    assert s["samples_with_fault"] == 10
    assert s["fdir"] == {
        "samples": 10, "with_wheel_fault": 8, "detected": 6, "missed": 1, "missed_unasked": 1, "false_alarms": 2,
        "false_alarm_samples": 2,
        # eight delays, the missed and the falsely isolated ones infinite: p50 the 4th smallest, p99 the largest
        "detection_delay_p50_s": pytest.approx(0.4), "detection_delay_p99_s": math.inf,
        "clipped_after_isolation": 1, "infeasible_after_isolation": 1}
    assert s["knowledge_within_3sigma"] == {"n": 10, "min": 0.97, "below_0p99": 2}
    assert "outage_variance_ratio" not in s
    # all detected: the p99 is the largest delay
    done = fault_summary(wheel_rows()[:6])["fdir"]
    assert (done["detected"], done["missed"]) == (6, 0) and done["detection_delay_p99_s"] == pytest.approx(0.6)


def test_the_outage_ratio_and_a_campaign_without_faults():
    ratio = [None, 0.9, 1.05, 1.2, 3.0]
    rows = [row(i, {"outage_variance_ratio": r, "knowledge_within_3sigma": 0.999}, {"fault_start_s": 1.0})
            for i, r in enumerate(ratio)]
    s = fault_summary(rows)
    assert s["outage_variance_ratio"] == {"n": 4, "max": 3.0, "above_1p1": 2} and "fdir" not in s
    assert fault_lines(s) == ["knowledge within 3σ: min 0.999, 0 samples below 0.99",
                              "outage variance ratio 10 s after: max 3, 2 samples above 1.1"]
    # no fault drawn, a filter and a detector that saw nothing: nothing is printed
    plain = [row(i, {"knowledge_within_3sigma": 0.97, "fdir": fdir(), "outage_variance_ratio": None}) for i in range(3)]
    quiet = fault_summary(plain)
    assert quiet["samples_with_fault"] == 0 and quiet["knowledge_within_3sigma"]["below_0p99"] == 3
    assert fault_lines(quiet) == [] and fault_lines({}) == []
    # ... but a false alarm is news
    plain[0]["metrics"]["fdir"] = fdir(detections=[alarm(0)], clipped=0.0, feasible_after=True)
    assert fault_lines(fault_summary(plain))[0] == ("wheel faults 0: detected 0, missed 0, false alarms 1 (1 sample); "
                                                    "cut after isolation 0, infeasible after it 0")


def test_the_summary_and_the_comparison_print_the_fault_lines():
    rows = wheel_rows()
    c = campaign("slew-rw", samples=len(rows))
    summary = summarize(c, dict(enumerate(rows)), {"samples": len(rows)})
    stored = json.loads(json.dumps(jsonable(summary)))  # as pptc show reads it: the infinite p99 is null
    assert stored["faults"]["fdir"]["detection_delay_p99_s"] is None
    want = ("wheel faults 8: detected 6, missed 1 (1 never asked for more than the threshold after the fault), "
            "false alarms 2 (2 samples); delay p50 0.4 s, p99 inf; cut after "
            "isolation 1, infeasible after it 1")
    assert fault_lines(stored["faults"]) == fault_lines(summary["faults"])
    assert fault_lines(summary["faults"])[0] == want
    text = summary_table(stored)
    assert want in " ".join(text.split()) and "knowledge within 3σ: min 0.97, 2 samples below 0.99" in text
    plain = [row(i, {"knowledge_within_3sigma": 0.97}) for i in range(3)]
    assert "3σ" not in summary_table(summarize(c, dict(enumerate(plain)), {"samples": 3}))
    # the comparison: per controller in comparison.json, and in its note
    stats = _controller_stats(rows)
    assert stats["faults"] == summary["faults"]
    comparison = {"scenario": "slew-rw", "family": "wheel-failure", "samples": len(rows), "seed": 0, "status": "x",
                  "message": "y", "metrics": {"pptc": stats | {"pass_criteria": list(c.pass_criteria)}}}
    table = comparison_table(json.loads(json.dumps(jsonable(comparison))))
    assert "delay p50 0.4 s, p99 inf" in " ".join(table.split())
    assert "3σ" not in comparison_table({**comparison, "metrics": {"pptc": _controller_stats(plain)}})


# ----------------------------------------------------------------------------------------- one run
def test_a_wheel_failure_campaign_runs_and_reports_the_detector(tmp_path, capsys):
    """Two samples of the wheel-failure family on slew-rw, cut short (31 s, 50 ms control), flown by pptc (the
    comparison's statistics are the same function, on hand-made rows above): each row carries its drawn wheel and
    start, the detector's report speaks of that fault, and the summary and its printout count them."""
    from scenarios.campaign import read_rows
    from scenarios.cli import main

    out = tmp_path / "mc"
    args = ["montecarlo", "slew-rw", "--config", "scenarios/configs/stress/wheel-failure-slew-rw.toml", "--samples",
            "2", "--out", str(out), "--set", "scenario.t_final=31.0", "--set", "scenario.control.period=0.05"]
    assert main(args) in (0, 1)
    rows, _ = read_rows(out)
    for r in rows.values():
        wheel = r["params"]["fault_wheel"]
        fault = {"wheel": wheel, "name": f"wheel{wheel}", "fault": "wheel_off",
                 "start_s": r["params"]["fault_start_s"], "end_s": None}
        assert r["metrics"]["fdir"]["wheel_faults"] == [fault]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["faults"]["samples_with_fault"] == 2 and summary["faults"]["fdir"]["with_wheel_fault"] == 2
    assert summary["faults"]["fdir"] == fault_summary(list(rows.values()))["fdir"]
    assert "wheel faults 2: detected " in " ".join(capsys.readouterr().out.split())
