"""drillstring-console in a real browser, against a real plant and controller on DDS.

Headless Chromium (Debian's ``chromium``; ``.ci/run`` installs it) driven by Playwright's
Python package with ``executable_path`` (no browser download): the page loads from the
console (its uPlot copy included), its plots grow, bad WOB input is refused on the page and
never reaches the plant, 20 kN set through the page reaches the plant (read back here from
the plant's own /diagnostics over DDS), the controller switch works, and a vd chosen on the
page is set through the controller's parameter service (its reference on controller/state
follows). A second test, without a browser, sets vd over the console's WebSocket and serves
20 WebSocket clients at once while one stalls, and finds the stalled one's drops on the
console's /diagnostics. ``DRILLSTRING_UPDATE_FIGURES=1`` also writes the screenshot to
``docs/figures/console.png`` (the README's).
"""

import asyncio
import json
import os
import random
import shutil
import socket
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# Flags known to work on these machines (no sandbox as root, no background networking)
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]
# this module's own ROS domain ids (the range given for this work: 170-189)
DOMAIN = random.SystemRandom().randint(175, 179)


def ready_url(proc, h) -> str:
    line = h.wait_for(lambda: next((ln for ln in proc.out.read_text().splitlines()
                                    if ln.startswith("ready http://")), None), 60,
                      f"{proc.name} to print its ready line\n{proc.output()}")
    return line.split()[1]


class Diagnostics:
    """The test's own DDS subscriptions: the latest /diagnostics values per status name, and
    the controller's reference (vd) from controller/state."""

    def __init__(self, domain: int) -> None:
        from drillstring_common.ros import topics
        from drillstring_common.ros.transport import create_transport

        self.transport = create_transport("dds", domain_id=domain)
        node = self.transport.create_node("console_test_probe", "/drillstring")
        self.latest: dict[str, dict[str, str]] = {}
        self.reference: float | None = None
        self.lock = threading.Lock()
        node.create_subscription(topics.DIAGNOSTICS.name, topics.DIAGNOSTICS.type_name,
                                 topics.DIAGNOSTICS.qos, self._on)
        node.create_subscription(topics.CONTROLLER_STATE.name, topics.CONTROLLER_STATE.type_name,
                                 topics.CONTROLLER_STATE.qos, self._on_state)
        self.stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on(self, msg) -> None:
        with self.lock:
            for st in msg.status:
                self.latest[st.name] = {kv.key: kv.value for kv in st.values}

    def _on_state(self, msg) -> None:
        with self.lock:
            self.reference = msg.data[1]  # stamp, reference, feedback, error, command, enabled

    def _spin(self) -> None:
        while not self.stop:
            self.transport.spin_once(0.1)

    def get(self, name: str) -> dict[str, str]:
        with self.lock:
            return dict(self.latest.get(name, {}))

    def close(self) -> None:
        self.stop = True
        self.thread.join(5)
        self.transport.close()


@pytest.fixture
def console_rig(nodes, h):
    common = ["--params-file", h.paper]
    plant = nodes(DOMAIN, "plant", "drillstring_sim.nodes.plant", "--time-mode", "sim",
                  "--rate", "2", "--diagnostics-period", "0.5", *common)
    ctrl = nodes(DOMAIN, "controller", "drillstring_control.nodes.controller", *common,
                 "--ros-args", "-p", "use_sim_time:=true")
    console = nodes(DOMAIN, "console", "drillstring_sim.nodes.console", "--port", "0",
                    "--outbox", "8", "--diagnostics-period", "0.5", "--ssi-window", "4")
    url = ready_url(console, h)
    diag = Diagnostics(DOMAIN)
    yield url, diag, console
    diag.close()
    assert console.stop() == 0, console.output()
    for p in (plant, ctrl):
        p.stop()


def test_console_in_chromium_plots_and_sets_wob_on_the_plant(console_rig, h, tmp_path):
    if CHROMIUM is None:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium; .ci/run "
                    "does it)")
    sync_api = pytest.importorskip("playwright.sync_api",
                                   reason="the playwright package is not installed "
                                   "(pip install -e '.[test]')")
    url, diag, _console = console_rig
    plant = "drillstring_plant: plant"
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                     args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 860})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(url)
        page.wait_for_function("window.uPlot !== undefined && window.consolePlots")
        page.wait_for_selector("#link.ok", timeout=30_000)

        def plotted() -> int:  # points in the speed plot's own data, as uPlot holds them
            return page.evaluate("consolePlots.speed[0].data[0].length")

        page.wait_for_function("consolePlots.speed[0].data[0].length > 200", timeout=60_000)
        n1 = plotted()
        page.wait_for_function(f"consolePlots.speed[0].data[0].length > {n1}", timeout=10_000)
        assert plotted() > n1, "the plots do not update"
        assert page.locator("#plot-speed canvas").count() == 1

        # bad input: refused on the page, and by the server when sent anyway
        for text, why in (("-5", "must be a finite number >= 0"), ("abc", "finite"),
                          ("", "finite")):
            page.fill("#wob-field", text)
            page.click("#wob-set")
            page.wait_for_function(
                "document.querySelector('#reply').className.includes('error')")
            assert why in page.inner_text("#reply")
        page.evaluate("socket.send(JSON.stringify({op: 'set_wob', value: -20000}))")
        page.wait_for_function("consoleStats.replies.some(r => !r.ok && "
                               "r.message.includes('>= 0'))")
        # vd through the page's choice: the controller's parameter service sets it, and its
        # reference on controller/state follows
        assert diag.reference == 6.0 or h.wait_for(lambda: diag.reference == 6.0, 20,
                                                   "the controller's reference at 6 rad/s")
        page.select_option("#vd-choice", "5")
        page.click("#vd-set")
        page.wait_for_function("consoleStats.replies.some(r => r.ok && "
                               "r.message.includes('vd = 5 rad/s set on'))", timeout=15_000)
        h.wait_for(lambda: diag.reference == 5.0, 10, "the controller's reference at 5 rad/s")
        page.wait_for_function("consoleStats.status && consoleStats.status.vd === 5",
                               timeout=15_000)

        # 20 kN through the slider's field and the button
        page.fill("#wob-field", "20")
        page.click("#wob-set")
        # the reply line still shows the vd answer (also "ok") until the WOB's comes back
        page.wait_for_function("document.querySelector('#reply').innerText.includes('20 kN')",
                               timeout=15_000)
        assert "20 kN sent" in page.inner_text("#reply")
        assert "ok" in page.get_attribute("#reply", "class")
        page.click("#ctrl-on")
        d = h.wait_for(lambda: (v := diag.get(plant)) and float(v["wob"]) == 20000.0 and v,
                       30, "the plant's /diagnostics to show WOB 20 kN")
        assert d["rejected_wob"] == "0"  # nothing invalid ever reached the plant
        page.wait_for_function("consoleStats.status && consoleStats.status.plant_wob === 20000",
                               timeout=30_000)
        page.wait_for_function("consoleStats.status.enabled === true", timeout=30_000)
        page.wait_for_function("consoleStats.status.ssi !== null || consoleStats.status.ssi_inf",
                               timeout=60_000)
        if os.environ.get("DRILLSTRING_UPDATE_FIGURES"):
            time.sleep(4.0)  # some closed-loop response in the README's picture
        shot = tmp_path / "console.png"
        page.screenshot(path=str(shot), full_page=True)
        assert shot.stat().st_size > 20_000
        assert errors == [], errors
        browser.close()
    if os.environ.get("DRILLSTRING_UPDATE_FIGURES"):
        shutil.copy(shot, ROOT / "docs" / "figures" / "console.png")
    c = diag.get("drillstring_console: console")
    # wob, vd and enable; the -20 kN the page sent raw
    assert int(c["commands"]) >= 3 and int(c["rejected_commands"]) >= 1
    assert (c["vd_requested"], c["vd_applied"]) == ("1", "1")


def test_twenty_browsers_are_served_while_one_stalls(console_rig, h):
    websockets = pytest.importorskip("websockets")
    url, diag, _console = console_rig
    ws_url = url.replace("http://", "ws://") + "ws"
    host, port = url.split("//")[1].rstrip("/").split(":")

    async def reader(i):
        async with websockets.connect(ws_url, max_size=None) as ws:
            kinds: dict[str, int] = {}
            t_last = None
            deadline = time.monotonic() + 30
            while kinds.get("samples", 0) < 15 and time.monotonic() < deadline:
                m = json.loads(await asyncio.wait_for(ws.recv(), 10))
                kinds[m["type"]] = kinds.get(m["type"], 0) + 1
                if m["type"] == "samples" and m["t"]:
                    assert t_last is None or m["t"][0] > t_last
                    t_last = m["t"][-1]
            return kinds

    async def set_vd(vd):  # as the page's "Apply vd" does, without a browser
        async with websockets.connect(ws_url, max_size=None) as ws:
            await ws.send(json.dumps({"op": "set_vd", "value": vd}))
            replies = []
            while not any("set on" in r["message"] or not r["ok"] for r in replies):
                m = json.loads(await asyncio.wait_for(ws.recv(), 15))
                if m["type"] == "reply":
                    replies.append(m)
            return replies

    async def run():
        replies = await set_vd(4.5)
        assert [r["ok"] for r in replies] == [True, True], replies
        assert replies[0]["message"].startswith("vd = 4.5 rad/s: asking /drillstring/")
        assert replies[1]["message"] == ("vd = 4.5 rad/s set on "
                                         "/drillstring/drillstring_controller")
        await asyncio.to_thread(h.wait_for, lambda: diag.reference == 4.5, 10,
                                "the controller's reference at 4.5 rad/s")
        s = socket.socket()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # before connect: a small window
        s.connect((host, int(port)))
        stalled = await websockets.connect(ws_url, sock=s, max_size=None)  # never reads
        results = await asyncio.gather(*(reader(i) for i in range(20)))
        for kinds in results:
            assert kinds.get("hello") == 1 and kinds.get("history") == 1
            assert kinds.get("samples", 0) >= 15 and kinds.get("status", 0) >= 1
        # the stalled browser's oldest updates were dropped, and counted on /diagnostics
        name = "drillstring_console: console"

        def stalled_drops():
            v = diag.get(name)
            return v and int(v.get("dropped_updates", "0")) > 0 and v
        v = await asyncio.to_thread(h.wait_for, stalled_drops, 30,
                                    "the console to report the stalled client's drops")
        per_client = {k: int(x) for k, x in v.items() if k.endswith(": dropped")}
        assert any(n > 0 for n in per_client.values()), v
        stalled.transport.abort()  # it never reads: no closing handshake to wait for

    asyncio.run(run())
