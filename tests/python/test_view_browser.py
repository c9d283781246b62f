"""`touchdown view` in a real browser (Debian's chromium, driven by playwright).

Real processes over real iceoryx2 services: a monitor on the shipped
monitor config (its own service prefix, capture folder and command socket),
the view, and replays of the shipped drop log. The page must show the trip
banner, the Vval the monitor reports in its status (within 1 %), the alarm
list with the first-out, the captured transient with a link to the drop
log the monitor wrote, refuse commands without the token, and clear the trip
on reset with it.

The delay from the monitor's decision (the trip alert's `decided_ns`,
CLOCK_MONOTONIC) to the banner being painted (the page's clock at the next
animation frame) is measured over several trips and printed, never asserted.
`TOUCHDOWN_VIEW_TRIPS` sets how many (default 5); `TOUCHDOWN_VIEW_SCREENSHOT`
a path to save the screenshot to (docs/img/view.png is made so).
"""

import json
import os
import pathlib
import shutil
import statistics
import subprocess
import tempfile
import time
import urllib.request

from playwright import sync_api as playwright_sync

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("TOUCHDOWN_BIN", str(ROOT / "target" / "debug" / "touchdown"))
LOG = ROOT / "configs" / "logs" / "synthetic-drop.csv"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

def monitor_config(tmp, prefix):
    """The shipped monitor config on this test's services, folder and socket."""
    text = (ROOT / "configs" / "monitor.toml").read_text()
    replaced = {
        'prefix = "touchdown"': f'prefix = "{prefix}"',
        'dir = "captures"': f'dir = "{tmp / "captures"}"',
        '# socket = "/run/touchdown/monitor/touchdown.sock"': f'socket = "{tmp / "monitor.sock"}"',
    }
    for old, new in replaced.items():
        assert old in text, f"configs/monitor.toml no longer has {old!r}"
        text = text.replace(old, new, 1)
    path = tmp / "monitor.toml"
    path.write_text(text)
    return path


def status_json(config):
    out = subprocess.run(
        [BIN, "monitor", "status", "--json", "--config", str(config)],
        capture_output=True,
        text=True,
        timeout=10,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def feed_ended(config):
    """The monitor's status once it counts the feed as lost, else None."""
    st = status_json(config)
    return None if st["feed_ok"] else st


def wait_until(pred, timeout_s, what):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def mono_to_wall_ms():
    """Offset wall clock - CLOCK_MONOTONIC, ms (the browser's clock is the wall clock)."""
    offsets = []
    for _ in range(5):
        w0 = time.time_ns()
        m = time.monotonic_ns()
        w1 = time.time_ns()
        offsets.append(((w0 + w1) / 2 - m) / 1e6)
    return statistics.median(offsets)


class Procs:
    """Child processes, stopped (SIGTERM, then SIGKILL) at the end."""

    def __init__(self, tmp):
        self.tmp = tmp
        self.procs = []

    def start(self, name, args, stdout=subprocess.DEVNULL):
        err = open(self.tmp / f"{name}.err", "w")
        p = subprocess.Popen([BIN, *args], stdout=stdout, stderr=err, text=True)
        self.procs.append((name, p))
        return p

    def stderr(self, name):
        path = self.tmp / f"{name}.err"
        return path.read_text() if path.exists() else ""

    def stop(self):
        for _, p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for _, p in reversed(self.procs):
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def replay(procs, prefix, name):
    return procs.start(
        name,
        ["replay", "--log", str(LOG), "--clearance", "250e-6", "--prefix", prefix, "--wait-for", "2"],
    )


def test_the_page_shows_the_trip_the_monitors_vval_and_clears_it_on_reset():
    assert os.access(CHROMIUM, os.X_OK), f"{CHROMIUM} missing: apt-get install chromium (.ci/run does)"
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="tdview-"))
    prefix = f"tdview-{os.getpid()}"
    config = monitor_config(tmp, prefix)
    procs = Procs(tmp)
    try:
        monitor = procs.start("monitor", ["monitor", "--config", str(config)])
        wait_until(
            lambda: subprocess.run(
                [BIN, "monitor", "status", "--config", str(config)], capture_output=True
            ).returncode
            == 0,
            15,
            "the monitor's first status",
        )
        token_file = tmp / "view.token"
        # A second monitor by prefix alone (none runs there): several on one page.
        view = procs.start(
            "view",
            [
                "view",
                "--config", str(config),
                "--prefix", f"{prefix}-none",
                "--listen", "127.0.0.1:0",
                "--token-file", str(token_file),
            ],
            stdout=subprocess.PIPE,
        )
        url = view.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), (url, procs.stderr("view"))
        assert token_file.stat().st_mode & 0o777 == 0o600
        token = token_file.read_text().strip()
        assert len(token) == 32 and token in procs.stderr("view")

        # The JSON snapshot, before any page.
        state = json.load(urllib.request.urlopen(url + "api/state", timeout=5))
        assert [m["label"] for m in state["monitors"]] == [prefix, f"{prefix}-none"]
        assert state["monitors"][0]["tripped"] is False

        with playwright_sync.sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                str(tmp / "chromium-profile"),
                executable_path=CHROMIUM,
                headless=True,
                args=CHROMIUM_ARGS,
                viewport={"width": 1400, "height": 1500},
            )
            page = ctx.pages[0] if ctx.pages else ctx.new_page()
            page.goto(url)
            page.wait_for_selector("#m0-b1-vval", timeout=15000)
            page.wait_for_function("document.querySelector('#m0-b0-vval').textContent !== '-'", timeout=15000)
            assert "no monitor yet" in page.inner_text("#m1-running")
            # Read-only without the token: the buttons are disabled, the API refuses.
            assert page.is_disabled("#m0-reset")
            r = page.request.post(url + "api/command", data={"monitor": 0, "command": "reset"})
            assert r.status == 401, r.text()
            r = page.request.post(
                url + "api/command",
                data={"monitor": 0, "command": "reset"},
                headers={"x-touchdown-token": "0" * 32},
            )
            assert r.status == 403, r.text()

            trips = int(os.environ.get("TOUCHDOWN_VIEW_TRIPS", "5"))
            delays_ms = []
            # Of which: decision -> the view's frame with the trip built.
            server_ms = []
            # decision -> the page got that frame.
            recv_ms = []
            page.on("dialog", lambda d: d.accept())
            for k in range(trips):
                rp = replay(procs, prefix, f"replay{k}")
                page.wait_for_selector("#m0-banner.shown", timeout=30000)
                shown = wait_until(
                    lambda: page.evaluate("window.__touchdown.bannerShown[0] || null"),
                    5,
                    "the banner's paint time",
                )
                assert shown["decided_ns"], shown
                decided_wall_ms = shown["decided_ns"] / 1e6 + mono_to_wall_ms()
                delays_ms.append(shown["wall_ms"] - decided_wall_ms)
                server_ms.append(shown["frame_sent_wall_ms"] - decided_wall_ms)
                if shown.get("frame_recv_wall_ms"):
                    recv_ms.append(shown["frame_recv_wall_ms"] - decided_wall_ms)
                assert rp.wait(timeout=30) == 0, procs.stderr(f"replay{k}")
                if k == 0:
                    check_first_trip(page, url, config)
                    page.fill("#token", token)
                    page.click("#token-set")
                    assert not page.is_disabled("#m0-reset")
                # Reset with the token: the banner goes, the monitor agrees.
                # The monitor keeps a trip whose vote still holds, and the
                # drop's Vval stays above danger while the feed counts as
                # live: reset once the monitor has seen the feed end (its
                # watchdog), as an operator resets after the drop.
                before = wait_until(lambda: feed_ended(config), 5, "the monitor to see the feed end")
                page.click("#m0-reset")
                try:
                    page.wait_for_selector("#m0-banner:not(.shown)", state="attached", timeout=10000)
                except playwright_sync.TimeoutError:
                    raise AssertionError(reset_failure(page, url, config, before, procs)) from None
                assert "accepted reset" in page.inner_text("#m0-cmd-out")
                after = status_json(config)
                assert after["tripped"] is False, (
                    "the page cleared the banner while the monitor still holds the trip",
                    after,
                )
            fps = page.evaluate("window.__touchdown.fps")
            frames = page.evaluate("window.__touchdown.frames")
            ctx.close()
        delays_ms.sort()
        p99 = delays_ms[min(len(delays_ms) - 1, int(0.99 * len(delays_ms)))]
        print(
            f"\nview: decision -> banner painted over {len(delays_ms)} trips: "
            f"median {statistics.median(delays_ms):.1f} ms, p99 {p99:.1f} ms, max {delays_ms[-1]:.1f} ms; "
            f"page {fps} frames/s ({frames} frames); of which decision -> view frame built: "
            f"median {statistics.median(server_ms):.1f} ms, decision -> page received it: "
            f"median {statistics.median(recv_ms) if recv_ms else float('nan'):.1f} ms"
        )
        assert monitor.poll() is None, procs.stderr("monitor")
    finally:
        procs.stop()
        shutil.rmtree(tmp, ignore_errors=True)


def check_first_trip(page, url, config):
    """After the first drop: Vval as the monitor says, alarms, transient, screenshot."""
    st = status_json(config)
    assert st["tripped"] is True
    # The feed has ended: the figures stand still. The page's Vval against
    # the monitor's status message, within 1 %.
    for b, bearing in enumerate(st["bearings"]):
        want = bearing["vval"]
        shown = float(page.inner_text(f"#m0-b{b}-vval"))
        assert abs(shown - want) <= 0.01 * abs(want), (bearing["name"], shown, want)
    banner = page.inner_text("#m0-banner")
    assert "TRIPPED" in banner and "RELEVITATE" in banner, banner
    fo = st["first_out"]
    assert f"first-out: {fo['bearing']} {fo['figure']} {fo['level']}" in page.inner_text("#m0-first-out")
    alarms = page.inner_text("#m0-alarms")
    assert "relevitate" in alarms and "FIRST-OUT" in alarms, alarms
    # The transient, with a link to the drop log the monitor captured.
    link = page.wait_for_selector("#m0-captures a", timeout=15000)
    href = link.get_attribute("href")
    csv = page.request.get(url.rstrip("/") + href)
    assert csv.status == 200 and csv.text().startswith("t,"), csv.text()[:200]
    assert "re-levitat" in page.inner_text("#m0-transient")
    shot = os.environ.get("TOUCHDOWN_VIEW_SCREENSHOT")
    path = pathlib.Path(shot) if shot else pathlib.Path(tempfile.gettempdir()) / f"touchdown-view-{os.getpid()}.png"
    page.screenshot(path=str(path), full_page=True)
    print(f"\nview: screenshot {path}")


def reset_failure(page, url, config, before, procs):
    """Why the banner stayed after reset: the monitor re-tripped, kept its
    trip, or cleared it while the page still shows it (the reset lost)."""
    after = status_json(config)
    view = json.load(urllib.request.urlopen(url + "api/state", timeout=5))["monitors"][0]
    seen = {k: (before[k], after[k]) for k in ("tripped", "trips", "resets", "feed_ok", "last_seq")}
    if after["resets"] == before["resets"]:
        why = "reset lost: the monitor never executed it"
    elif after["tripped"] and after["trips"] > before["trips"]:
        why = "re-tripped: the monitor tripped again after the reset"
    elif after["tripped"]:
        why = (
            "the trip stands: the monitor executed the reset and kept its trip "
            "(its vote still held: a bearing above danger on a feed it counted live)"
        )
    elif view["tripped"]:
        why = "reset lost in the view: the monitor cleared the trip, the view still says tripped"
    else:
        why = "reset lost in the page: the monitor and the view cleared the trip, the page still shows it"
    return (
        f"the banner did not clear within 10 s of reset: {why}; monitor before -> after: {seen}; "
        f"command: {page.inner_text('#m0-cmd-out')!r}; view: tripped {view['tripped']}, "
        f"last trip {view['last_trip']}; monitor log:\n{procs.stderr('monitor')[-3000:]}"
    )
