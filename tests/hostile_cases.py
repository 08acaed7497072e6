"""Hostile command lines, run by hand as a user would (not collected by pytest):

    .venv/bin/python tests/hostile_cases.py [WORKDIR]

prints one Markdown row per case (group, command, exit code, last stderr line), flags any traceback, any
refused case that changed its folder and any written folder whose summary does not list exactly its files,
and ends with a tally. WORKDIR (default: a new temporary folder) is emptied first.
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

P = str(Path(sys.executable).with_name("pptc"))
REPO = Path(__file__).resolve().parents[1]
W = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="pptc-hostile-"))
shutil.rmtree(W, ignore_errors=True)
W.mkdir(parents=True)
os.chdir(W)
S = ["--set", "t_final=31.0", "--set", "control.period=0.01", "--no-record", "--quiet"]
MC = ["--set", "scenario.t_final=31.0", "--set", "scenario.control.period=0.05", "--quiet"]
# fixtures
(W / "adir").mkdir()
(W / "afile").write_text("x")
(W / "bin.toml").write_bytes(b"\x00\xff\xfe\x01" * 10)
(W / "latin.toml").write_bytes("t_final = 40.0 # caf\xe9\n".encode("latin-1"))
(W / "bad.toml").write_text("t_final = = 3\n")
(W / "unk.toml").write_text("nope = 1\n")
(W / "type.toml").write_text('t_final = "long"\n')
(W / "empty.toml").write_text("")
(W / "ex1.toml").write_text("sigma_bars = [20.0]\n")
(W / "ok.toml").write_text("t_final = 40.0\n")
(W / "foreign").mkdir()
(W / "foreign/thesis.tex").write_text("mine")
(W / "sumdir/summary.json").mkdir(parents=True)
for name, data in [("list", b"[1,2]"), ("binsum", b"\xff\x00"), ("badjson", b'{"status": '), ("nullsum", b"null")]:
    (W / name).mkdir()
    (W / name / "summary.json").write_bytes(data)
(W / "emptydir").mkdir()
os.symlink(W / "afile", W / "link-to-file")
os.symlink(W / "nowhere", W / "dangling")
subprocess.run([P, "run", "slew", "--out", "good", *S[:-2], "--quiet"], check=True)
subprocess.run([P, "montecarlo", "slew", "--samples", "2", "--out", "mc", *MC], check=False)  # 2 samples: exit 1
subprocess.run([P, "compare", "slew", "--out", "cmp", *S], check=False)
os.symlink(W / "good", W / "link-to-run")
strnum = W / "strnum"
shutil.copytree(W / "good", strnum)
s = json.loads((strnum / "summary.json").read_text())
s["wall_time_s"] = "x"
s["sim_time_s"] = [1]
s["table"] = 3
(strnum / "summary.json").write_text(json.dumps(s))
dup = W / "mcdup"
shutil.copytree(W / "mc", dup)
l = (dup / "samples.jsonl").read_bytes().splitlines(keepends=True)
(dup / "samples.jsonl").write_bytes(b"".join(l) + l[0])
cor = W / "mccor"
shutil.copytree(W / "mc", cor)
(cor / "samples.jsonl").write_bytes(l[0] + b"garbage\n" + l[1])
(W / "sc.toml").write_bytes((REPO / "scenarios/configs/default_spacecraft.toml").read_bytes())
(W / "scbin.toml").write_bytes(b"\xff\xfe")


def snap(p):
    p = Path(p)
    if p.is_symlink() and not p.exists():
        return "dangling"
    if not p.exists():
        return None
    if p.is_file():
        return p.read_bytes()
    return {str(q.relative_to(p)): (q.read_bytes() if q.is_file() else "dir") for q in sorted(p.rglob("*"))}


cases = []


def case(group, args, out=None):
    cases.append((group, args, out))


V = [
    ("t_final", ["inf", "nan", "-1", "0", "1e9", "1e300", '"abc"', "true", "[1]", "5.0"]),
    ("control.period", ["0", "-1", "0.0005", "0.2", "0.0015", "nan", '"fast"']),
    ("physics.timestep", ["0", "-1", "nan", "1e-300", "1.0", "0.003"]),
    ("physics.integrator", ['"RK45"', "1"]),
    ("reference.profile", ['"circle"', '"step"', "3"]),
    ("reference.angle_deg", ["1e308", "nan", "720", "0.0"]),
    ("reference.axis", ["[0.0,0.0,0.0]", "[1.0,2.0]", "[nan,0.0,1.0]", '"z"']),
    ("reference.duration", ["0", "-1", "40.0"]),
    ("controller.kind", ['"x"', "1"]),
    ("controller.T", ["0", "-1", "1e9", "nan"]),
    ("controller.rho_0_deg", ["0", "-1", "0.001"]),
    ("controller.rho_T_deg", ["-1", "2.0", "0", "inf"]),
    ("controller.sigma_bar", ["1.0", "0.5", "nan"]),
    ("controller.varsigma_z", ["[0.4,3.0]", "[1.0]", "[nan,1.0]"]),
    ("controller.epsilon_floor", ["1.0", "-1.0"]),
    ("controller.K", ["-1", "nan"]),
    ("controller.dsc_tau", ["0"]),
    ("controller.recovery", ['"maybe"', "1", '"OFF"']),
    ("controller.recovery_time", ["0", "-1", "nan", "inf", '"10"']),
    ("controller.recovery_trigger", ["0", "1", "1.5", "-0.5", "nan"]),
    ("controller.recovery_upsilon", ["0", "nan"]),
    ("controller.on_infeasible", ['"ignore"', "true"]),
    ("uncertainty.inertia_scale", ["[0.0,1.0,1.0]", "[-1.0,1.0,1.0]", "[1.0,1.0]", "[inf,1.0,1.0]"]),
    ("uncertainty.panel_stiffness_scale", ["0", "-1", "nan"]),
    ("precision_deg", ["-1", "0", "nan"]),
    ("margin_target", ["nan", "2.0", "1.0"]),
    ("spacecraft.file", ['"missing.toml"', f'"{W}/adir"', '"/dev/null"', f'"{W}/scbin.toml"', f'"{W}/ok.toml"']),
    (
        "spacecraft.overrides",
        [
            '["nope"]',
            '["actuator.torque_limit = [1.0]"]',
            '["panels[7].stiffness = 1.0"]',
            '["hub.inertia = nan"]',
            '["actuator.nope = 1"]',
            '"x"',
        ],
    ),
]
for key, vals in V:
    for v in vals:
        case("value", ["run", "slew", *S, "--set", f"{key}={v}", "--out", f"v-{len(cases)}"], f"v-{len(cases)}")
FAULTS = [  # hostile [[faults]] tables, through spacecraft.overrides of the reaction-wheel slew
    '{kind = "wheel_of", wheel = 1, start = 5.0}',
    '{kind = "wheel_off", wheel = 1, start = 5.0, end = 2.0}',
    '{kind = "wheel_off", wheel = 4, start = 5.0}',
    '{kind = "wheel_off", wheel = -1, start = 5.0}',
    '{kind = "wheel_off", wheel = 1, start = nan}',
    '{kind = "torque_drop", factor = 0.0, start = 5.0}',
    '{kind = "torque_drop", factor = 1.5, start = 5.0}',
    '{kind = "gyro_bias_step", bias_B = [1e-5, 0.0], start = 5.0}',
    '{kind = "wheel_off", wheel = 1, start = 5.0}, {kind = "wheel_stuck", wheel = 1, start = 8.0}',
    '{kind = "star_tracker_outage", start = 5.0, wheel = 1}',
]
for f in FAULTS:
    ov = "spacecraft.overrides=['faults = [" + f + "]']"
    case("faults", ["run", "slew-rw", *S, "--set", ov, "--out", f"f-{len(cases)}"], f"f-{len(cases)}")
for item in ["t_final", "=1", "nope=1", "controller.=1", "t_final.x=1", ".t_final=1", "controller=1", "=", ""]:
    case("--set syntax", ["run", "slew", *S, "--set", item, "--out", f"s-{len(cases)}"], f"s-{len(cases)}")
for f in [
    "missing.toml",
    "adir",
    "bin.toml",
    "latin.toml",
    "bad.toml",
    "unk.toml",
    "type.toml",
    "empty.toml",
    "ex1.toml",
    "/dev/null",
    "ok.toml",
]:
    case("--config", ["run", "slew", *S, "--config", f, "--out", f"c-{len(cases)}"], f"c-{len(cases)}")
for o in [
    "",
    "/",
    "afile",
    "afile/sub",
    "/proc/x",
    "/sys/x",
    "foreign",
    "mc",
    "cmp",
    "sumdir",
    "list",
    "emptydir",
    "link-to-file",
    "dangling",
    "link-to-run",
    "good",
    "a/b/c/new",
]:
    case("--out", ["run", "slew", *S, "--out", o], None if not o or o.startswith("/") else o)
case("--out", ["run", "slew", *S, "--out", "foreign", "--force"], "foreign")
for a in [["--seed", "-1"], ["--seed", "abc"], ["--seed", str(2**64)], ["--controller", "nope"], ["--bogus"]]:
    case("options", ["run", "slew", *S, *a, "--out", f"o-{len(cases)}"], f"o-{len(cases)}")
case("options", ["run", "nope", "--out", "o-x"], "o-x")
case("options", ["run", "paper-ex1", "--controller", "pptc", "--out", "o-y"], "o-y")
for a in [
    ["--set", "output_dt=1e-12"],
    ["--set", "t_final=1e12"],
    ["--set", "sigma_bars=[]"],
    ["--set", "x0=nan"],
    ["--set", 'solver.engine="compiled"'],
    ["--set", "T=-1"],
]:
    case("paper-ex1", ["run", "paper-ex1", "--no-record", "--quiet", *a, "--out", f"p-{len(cases)}"], f"p-{len(cases)}")
for a in [["--set", "output_dt=1e-12"], ["--set", "t_final=1e12"], ["--set", 'controllers=["nope"]']]:
    case("paper-ex2", ["run", "paper-ex2", "--no-record", "--quiet", *a, "--out", f"p-{len(cases)}"], f"p-{len(cases)}")
for d in [
    "list",
    "binsum",
    "badjson",
    "nullsum",
    "sumdir",
    "strnum",
    "missing",
    "emptydir",
    "foreign",
    "afile",
    "mc",
    "cmp",
    "good",
]:
    case("show", ["show", d])
for d in ["missing", "good", "adir"]:
    case("view", ["view", d])
for a in [
    ["--samples", "0"],
    ["--samples", "-1"],
    ["--samples", "100000000"],
    ["--workers", "0"],
    ["--workers", "5000"],
    ["--batch", "0"],
    ["--executor", "nope"],
    ["--only", "-1"],
    ["--seed", "-1"],
    ["--set", "scenario.t_final=inf"],
    ["--set", "dispersion.panels.stiffness_pct=-5.0"],
    ["--set", "required_pass_rate=nan"],
    ["--set", "controller.rho_T=1.0"],  # a near miss of a scenario key: "did you mean 'rho_T_deg'?"
    ["--set", "controller.T=nan"],  # a scenario key as in pptc run, its value refused
    ["--config", "bin.toml"],
    ["--config", "adir"],
]:
    case("montecarlo", ["montecarlo", "slew", *MC, *a, "--out", f"m-{len(cases)}"], f"m-{len(cases)}")
for o, extra in [
    ("good", []),
    ("foreign", []),
    ("mcdup", []),
    ("mccor", []),
    ("mc", ["--seed", "3"]),
    ("mc", ["--samples", "3"]),
    ("afile", []),
]:
    case("montecarlo folder", ["montecarlo", "slew", "--samples", "2", *MC, "--out", o, *extra], o)
for a in [
    ["--set", "controller.rho_T_deg=-1"],
    ["--set", 'reference.profile="step"'],
    ["--out", "good"],
    ["--out", "foreign"],
]:
    case(
        "compare",
        ["compare", "slew", *S, *([] if "--out" in a else ["--out", f"k-{len(cases)}"]), *a],
        a[1] if "--out" in a else f"k-{len(cases)}",
    )
for a in [
    ["--samples", "0"],
    ["--samples", "2", "--stress", "../slew"],
    ["--samples", "2", "--stress", "nope"],
    ["--samples", "2", "--workers", "0"],
    ["--samples", "2", "--no-record"],
    ["--stress", "pulses"],
    ["--samples", "2", "--set", "dispersion.initial.attitude_deg=5.0",
     "--set", 'dispersion.initial.distribution="uniform"'],
    ["--samples", "2", "--out", "mc"],
    ["--samples", "2", "--out", "cmp"],
    ["--samples", "2", "--out", "foreign"],
]:
    case(
        "compare --samples",
        ["compare", "slew", *MC, *([] if "--out" in a else ["--out", f"q-{len(cases)}"]), *a],
        a[a.index("--out") + 1] if "--out" in a else f"q-{len(cases)}",
    )
case("paper", ["paper", "--out", "afile", "--quiet", "--no-record"], "afile")
case("config", ["config", "nope"])

tally, bad = {}, []
for group, args, out in cases:
    before = snap(W / out) if out else None
    p = subprocess.run([P, *args], capture_output=True, text=True, timeout=600)
    after = snap(W / out) if out else None
    tb = "Traceback" in p.stderr
    flag = ""
    if p.returncode not in (0, 1, 2, 130) or tb:
        flag = "BAD-EXIT/TRACEBACK"
    elif p.returncode == 2 and before != after and args[0] != "show":
        flag = "CHANGED-ON-REFUSAL"
    elif p.returncode in (0, 1) and out and args[0] == "run" and Path(W / out).is_dir():
        try:
            s = json.loads((W / out / "summary.json").read_text())
            if sorted(os.listdir(W / out)) != s["files"]:
                flag = "INCONSISTENT"
        except Exception as e:
            flag = f"NO-SUMMARY {e!r}"
    msg = (p.stderr.strip().splitlines() or [""])[-1]
    tally[p.returncode] = tally.get(p.returncode, 0) + 1
    shown = " ".join(args).replace(" ".join(S), "…").replace(" ".join(MC), "…")
    line = f"| {group} | `pptc {shown}` | {p.returncode} | {msg[:160]} |"
    print(line + (f" **{flag}**" if flag else ""), flush=True)
    if flag:
        bad.append(line)
print(f"\n{len(cases)} cases; exit codes {tally}; flagged {len(bad)}")
