"""Screenshots of recordings in Rerun's web viewer, headless (the pictures in README.md and docs/images/).

Serves one ``.rrd`` with ``rerun --serve-web`` on 127.0.0.1, opens it in headless Chromium (software GL:
``--use-angle=swiftshader``) driven through the DevTools protocol, waits for the viewer to load the data
(it needs real time: 45-90 s on a 2-core machine), optionally clicks (e.g. on a tab) and captures a PNG.
A ``.rbl`` blueprint next to the recording replaces its default layout (the viewer applies it to the
recording with the same application id), which is how a picture shows another tab or view.

Needs Debian's ``chromium`` (``apt-get install chromium``) and ``websockets`` (a dependency of mujoco; only
this script uses it). Usage::

    .venv/bin/python docs/screenshots.py RECORDING.rrd OUT.png [--blueprint B.rbl] [--wait 75]
        [--size 1600x1000] [--click X,Y ...]
    .venv/bin/python docs/screenshots.py --readme    # every picture of the README, from fresh runs
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IMAGES = ROOT / "docs" / "images"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(p: subprocess.Popen) -> None:
    """Stop a process and its children (the rerun entry point starts the viewer server as a child)."""
    try:
        os.killpg(p.pid, signal.SIGTERM)
        p.wait(10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        os.killpg(p.pid, signal.SIGKILL)


def _serve(rrd: Path, blueprint: Path | None, log) -> tuple[subprocess.Popen, str]:
    """``rerun --serve-web`` on this machine only; returns the process and the viewer URL it prints."""
    rerun = Path(sys.executable).with_name("rerun")
    web, grpc = _free_port(), _free_port()
    cmd = [str(rerun), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web), "--port", str(grpc),
           str(rrd)] + ([str(blueprint)] if blueprint else [])
    p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{web}?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
    for _ in range(100):
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{web}", timeout=1).close()
            return p, url
        except OSError:
            time.sleep(0.2)
    _stop(p)
    raise RuntimeError(f"rerun --serve-web did not start: {' '.join(cmd)}")


def _chromium(size: str, log, profile: str) -> tuple[subprocess.Popen, str]:
    """Headless Chromium with a DevTools port; returns the process and its page's websocket URL."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise RuntimeError("chromium not found (Debian: apt-get install chromium)")
    port = _free_port()
    w, h = size.split("x")
    flags = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             f"--window-size={w},{h}", f"--remote-debugging-port={port}", f"--user-data-dir={profile}"]
    p = subprocess.Popen([exe, *flags, "about:blank"], stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    for _ in range(100):
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=1) as r:
                pages = [x for x in json.load(r) if x.get("type") == "page"]
            if pages:
                return p, pages[0]["webSocketDebuggerUrl"]
        except OSError:
            pass
        time.sleep(0.2)
    _stop(p)
    raise RuntimeError("chromium's DevTools port did not answer")


class _DevTools:
    """The few DevTools-protocol calls used here, over one websocket."""

    def __init__(self, ws):
        self.ws = ws
        self.n = 0

    def call(self, method: str, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv(timeout=120))
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def click(self, x: float, y: float) -> None:
        for kind, dx in (("mousePressed", 0), ("mouseMoved", 1), ("mouseReleased", 1)):
            self.call("Input.dispatchMouseEvent", type=kind, x=x + dx, y=y, button="left", clickCount=1)


def screenshot(rrd: Path, png: Path, blueprint: Path | None = None, wait: float = 75.0, size: str = "1600x1000",
               clicks: tuple[tuple[float, float], ...] = ()) -> Path:
    """Serve ``rrd``, open it headless, wait ``wait`` s, click ``clicks`` (2 s apart), save ``png``."""
    from websockets.sync.client import connect

    png.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile() as log, tempfile.TemporaryDirectory(prefix="pptc-chromium-") as profile:
        server, url = _serve(rrd, blueprint, log)
        browser = None
        try:
            browser, ws_url = _chromium(size, log, profile)
            with connect(ws_url, max_size=None, open_timeout=30) as ws:
                dt = _DevTools(ws)
                dt.call("Page.enable")
                dt.call("Page.navigate", url=url)
                time.sleep(wait)
                for x, y in clicks:
                    dt.click(x, y)
                    time.sleep(2.0)
                data = dt.call("Page.captureScreenshot", format="png")["data"]
            png.write_bytes(base64.b64decode(data))
        finally:
            if browser is not None:
                _stop(browser)
            _stop(server)
    return png


# (picture, scenario, tab or None for the recording's default layout, caption); README.md and docs/ show them
PICTURES = (
    ("slew.png", "slew", None, "the default slew: e/rho per axis inside ±1, log10 |e| against log10 rho"),
    ("paper_ex2_fig2.png", "paper-ex2", "Fig. 2: e, x1, x2", "Example 2, the paper's Fig. 2"),
    ("paper_ex2_fig3.png", "paper-ex2", "Fig. 3: u, xi, r", "Example 2, the paper's Fig. 3"),
    ("paper_ex2_fig4.png", "paper-ex2", "Fig. 4: omega_1, estimates, sigma", "Example 2, the paper's Fig. 4"),
    ("paper_ex2_ablations.png", "paper-ex2", "baselines and ablations", "Example 2, the other controllers"),
)


def _tab_blueprint(scenario: str, run: Path, tab: str, rbl: Path) -> Path:
    """A copy of the run's default layout with another tab active, saved as ``rbl``."""
    import tomllib

    import numpy as np

    from scenarios.recording.paper import example2_blueprint, example2_series

    if scenario != "paper-ex2":
        raise ValueError(f"no tab pictures for {scenario}")
    with np.load(run / "timeseries.npz") as z:
        ts = example2_series({k: z[k] for k in z.files})
    T = tomllib.loads((run / "config.toml").read_text())["T"]
    example2_blueprint(ts, T, float(ts["proposed"]["rho"][-1]), active_tab=tab).save("pptc-paper-ex2", str(rbl))
    return rbl


def _readme_pictures(wait: float) -> None:
    """Run the scenarios with their default configs into a temporary folder and take every picture."""
    sys.path.insert(0, str(ROOT))
    pptc = str(Path(sys.executable).with_name("pptc"))
    with tempfile.TemporaryDirectory(prefix="pptc-pictures-") as tmp:
        for png, scenario, tab, caption in PICTURES:
            run = Path(tmp) / scenario
            if not run.exists():
                subprocess.run([pptc, "run", scenario, "--out", str(run), "--quiet"], check=True)
            rbl = _tab_blueprint(scenario, run, tab, Path(tmp) / f"{png}.rbl") if tab else None
            out = screenshot(run / "recording.rrd", IMAGES / png, rbl, wait=wait)
            print(f"{out.relative_to(ROOT)}: {caption}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rrd", nargs="?", type=Path)
    ap.add_argument("png", nargs="?", type=Path)
    ap.add_argument("--blueprint", type=Path, help="a .rbl layout to use instead of the recording's default")
    ap.add_argument("--wait", type=float, default=75.0, help="seconds to let the viewer load (default 75)")
    ap.add_argument("--size", default="1600x1000", help="window size WxH in pixels (default 1600x1000)")
    ap.add_argument("--click", action="append", default=[], help="X,Y: click there after the wait (repeatable)")
    ap.add_argument("--readme", action="store_true", help="take every picture of the README from fresh runs")
    a = ap.parse_args(argv)
    if a.readme:
        _readme_pictures(a.wait)
        return 0
    if a.rrd is None or a.png is None:
        ap.error("give RECORDING.rrd and OUT.png, or --readme")
    if not re.fullmatch(r"\d+x\d+", a.size):
        ap.error(f"--size must be WxH in pixels, got {a.size!r}")
    clicks = tuple(tuple(float(v) for v in c.split(",")) for c in a.click)
    print(screenshot(a.rrd, a.png, a.blueprint, a.wait, a.size, clicks))
    return 0


if __name__ == "__main__":
    sys.exit(main())
