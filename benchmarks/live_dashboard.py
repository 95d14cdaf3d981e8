"""The live session page in headless Chromium, fed by a 1 kHz device: end-to-end latency (device sample →
drawn on the chart), frames the charts draw per second, the requestAnimationFrame rate and the page's CPU.

No simulator runs at 1 kHz by default (``devices.sim.kinds``: every kind's control rate is 500 Hz, its physics
1 kHz), so a PVSED simulator is started with ``--rate 1000`` next to the platform, with its own runtime, on
the platform's bus; the backend finds it on the bus like any device. Its runtime sends 50 batches of 20
samples a second. Its watchdog is widened to 0.5 s (500 periods): with the browser, the rest of the
platform and other work on two shared cores, 20 periods (20 ms) and even 40 tripped it within seconds in
some runs, ending the session; this measures the dashboard, not the control loop (``runtime_timing`` does).
The page keeps a 20 s window (``LIVE_WINDOW_S``); the figures are taken once 10 s and once 20 s of 1 kHz
data are in it.

Figures per phase, over ``seconds`` of wall time (the page's own counters, ``window.__rehab``):
- ``latency_ms``: per batch, its oldest sample's wall time (the runtime's ``wall_time`` stamp minus the
  batch's span) to the moment the last chart that shows it was drawn (uPlot's draw hook): p50, p95, max. The
  browser and the runtime read the same clock here (one machine).
- ``charts_fps``: draws of the charts per second; ``raf_hz``: requestAnimationFrame callbacks per second (the
  browser's frame rate: what the charts could reach).
- ``draw_ms``: one redraw, from the charts' update (decimation included) to the last chart drawn (the
  page's last 300 redraws).
- ``cpu``: the renderer's main thread busy (CDP ``Performance.getMetrics``: ``TaskDuration``, of it
  ``ScriptDuration`` and layout + style) and the renderer process's CPU (``ProcessTime``), in CPU seconds
  per wall second; and ``main_thread_busy_wall``, its tasks in wall time: far above the CPU figure, the
  main thread is waiting for a CPU (a loaded machine), and frames come late whatever the page does.
- the machine's load average before and after: other work on a two-core machine moves every figure.

The benchmark then opens the page again with its 3D view (the test spares it): ``window_20s_with_3d_view``.

``python -m benchmarks --only live_dashboard``; ``tests/e2e/test_live_performance.py`` runs the same
measurement and writes it as a JSON artifact.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from benchmarks.browser import VIEWPORT, platform_and_browser, unavailable
from benchmarks.stack import DEMO_PASSWORD, ROOT, Stack
from devices.node import realtime

FAST_DEVICE = "pvsed-1khz"
FAST_RATE_HZ = 1000.0
WATCHDOG_S = 0.5  # the simulator's watchdog, widened from 20 periods (20 ms at 1 kHz): see above
GOALS = {"latency_p95_ms": 100.0, "charts_fps": 30.0}  # the dashboard issue's goals, on localhost


@contextmanager
def fast_device(endpoint: str, folder: Path, device_id: str = FAST_DEVICE,
                rate_hz: float = FAST_RATE_HZ) -> Iterator[list[subprocess.Popen]]:
    """A PVSED simulator at ``rate_hz`` and its runtime, Zenoh clients of ``endpoint``; stopped on exit. Both
    ask for real-time scheduling as the launcher's control loops do (``devices.node.realtime``), on every CPU:
    the launcher's own device keeps the last one."""
    folder.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, realtime.ENV: "spread"}
    commands = {
        f"sim-{device_id}": ["devices.sim", "pvsed", "--id", device_id, "--rate", f"{rate_hz:g}", "--mode", "client",
                             "--connect", endpoint, "--log-level", "WARNING",
                             "--watchdog-periods", str(round(WATCHDOG_S * rate_hz))],
        f"runtime-{device_id}": ["controllers.runtime", "--device", device_id, "--mode", "client", "--connect",
                                 endpoint, "--spool-dir", str(folder / "spool")],
    }
    procs: list[subprocess.Popen] = []
    try:
        for name, args in commands.items():
            with open(folder / f"{name}.log", "wb") as log:
                procs.append(subprocess.Popen([sys.executable, "-m", *args], cwd=ROOT, env=env, stdout=log,
                                              stderr=subprocess.STDOUT))
        yield procs
    finally:
        for proc in reversed(procs):  # the runtime first: it stops its session before the device goes
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


def wait_online(stack: Stack, device_id: str, procs: list[subprocess.Popen], timeout: float = 30.0) -> None:
    with stack.client() as client:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(p.poll() is not None for p in procs):
                raise AssertionError(f"the {device_id} simulator or runtime exited ({[p.returncode for p in procs]})")
            entry = next((d for d in client.get("/api/v1/devices").json() if d["device_id"] == device_id), None)
            if entry and entry["online"] and entry["runtime_online"] and entry["info"]:
                assert entry["info"]["rate_hz"] == FAST_RATE_HZ, entry["info"]
                return
            time.sleep(0.2)
    raise AssertionError(f"{device_id} not online on the bus after {timeout} s")


def start_session(stack: Stack, device_id: str, username: str = "therapist") -> int:
    with stack.client(username) as client:
        patient = client.get("/api/v1/patients").json()["items"][0]["id"]
        response = client.post("/api/v1/sessions", json={"patient_id": patient, "device_id": device_id,
                                                         "controller": "tpi", "params": {}, "supervision": "local"})
        assert response.status_code == 201, response.text
        return response.json()["id"]


def stop_session(stack: Stack, session_id: int, username: str = "therapist") -> None:
    with stack.client(username) as client:
        client.post(f"/api/v1/sessions/{session_id}/stop")


_RAF_COUNTER = """() => {
  if (window.__rafCount !== undefined) return;
  window.__rafCount = 0;
  const tick = () => { window.__rafCount++; requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
}"""

_COUNTERS = """() => ({draws: window.__rehab.chartDraws || 0, raf: window.__rafCount || 0,
  samples: window.__rehab.samplesReceived, latency: window.__rehab.latency || null,
  drawMs: window.__rehab.drawMs || null})"""


def _metrics(cdp) -> dict[str, float]:
    return {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}


def _percentile(values: list[float], p: float) -> float | None:
    """Linear interpolation between the closest ranks (numpy's default), as the page computes it."""
    if not values:
        return None
    ordered = sorted(values)
    rank = p / 100 * (len(ordered) - 1)
    lo = int(rank)
    hi = min(len(ordered) - 1, lo + 1)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (rank - lo)


def measure(page, seconds: float) -> dict:
    """The live page's figures over the next ``seconds`` (the page must show a live session)."""
    cpu = page.context.new_cdp_session(page)  # task durations in the thread's CPU time
    cpu.send("Performance.enable", {"timeDomain": "threadTicks"})
    clock = page.context.new_cdp_session(page)  # the same in wall time: CPU time plus waiting for a CPU
    clock.send("Performance.enable", {"timeDomain": "timeTicks"})
    page.evaluate(_RAF_COUNTER)
    time.sleep(0.5)
    load_before = os.getloadavg()
    m0, w0, c0, t0 = _metrics(cpu), _metrics(clock), page.evaluate(_COUNTERS), time.monotonic()
    # the page keeps its last 500 latencies (~10 s): read them every few seconds, the new ones by their count
    window: list[float] = []
    seen = c0["latency"]["count"] if c0["latency"] else 0
    end = t0 + seconds
    while True:
        time.sleep(max(0.0, min(4.0, end - time.monotonic())))
        latency = page.evaluate("window.__rehab.latency || null")
        if latency:
            new = latency["count"] - seen
            window += latency["recent"][-new:] if new > 0 else []
            seen = latency["count"]
        if time.monotonic() >= end:
            break
    m1, w1, c1, wall = _metrics(cpu), _metrics(clock), page.evaluate(_COUNTERS), time.monotonic() - t0
    load_after = os.getloadavg()
    cpu.detach()
    clock.detach()

    def per_s(name: str, a: dict = m0, b: dict = m1) -> float | None:
        if name not in a or name not in b:
            return None
        return round((b[name] - a[name]) / wall, 3)

    layout_style = (per_s("LayoutDuration") or 0.0) + (per_s("RecalcStyleDuration") or 0.0)
    draw_ms = c1["drawMs"] or {}
    return {
        "seconds": round(wall, 2),
        "samples_per_s": round((c1["samples"] - c0["samples"]) / wall, 1),
        "latency_ms": {"batches": len(window),
                       "p50": _round(_percentile(window, 50)), "p95": _round(_percentile(window, 95)),
                       "max": _round(max(window) if window else None)},
        "charts_fps": round((c1["draws"] - c0["draws"]) / wall, 1),
        "raf_hz": round((c1["raf"] - c0["raf"]) / wall, 1),
        "draw_ms": {"p50": _round(draw_ms.get("p50")), "p95": _round(draw_ms.get("p95")),
                    "max": _round(draw_ms.get("max"))},
        "cpu": {"main_thread_busy": per_s("TaskDuration"), "script": per_s("ScriptDuration"),
                "layout_and_style": round(layout_style, 3), "renderer_process": per_s("ProcessTime"),
                "main_thread_busy_wall": per_s("TaskDuration", w0, w1)},
        "load_avg_1m": {"before": round(load_before[0], 2), "after": round(load_after[0], 2)},
    }


def _round(value: float | None, digits: int = 1) -> float | None:
    return None if value is None else round(value, digits)


def wait_samples(page, at_least: int, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while page.evaluate("window.__rehab.samplesReceived") < at_least:
        if time.monotonic() > deadline:
            raise AssertionError(f"fewer than {at_least} live samples after {timeout} s")
        time.sleep(0.2)


def measure_session_page(page, base_url: str, session_id: int, seconds: float) -> dict:
    """Open the session's live page and measure it with 10 s, then 20 s of 1 kHz data in its window."""
    page.goto(f"{base_url}/sessions/{session_id}")
    page.get_by_test_id("chart-angles").locator("canvas").first.wait_for(timeout=15_000)
    result = {"device": FAST_DEVICE, "rate_hz": FAST_RATE_HZ, "cpus": os.cpu_count(), "goals": GOALS}
    for label, window_s in (("window_10s", 10), ("window_20s", 20)):
        wait_samples(page, int(window_s * FAST_RATE_HZ), timeout=window_s * 3 + 10)
        result[label] = measure(page, seconds)
    result["shown"] = page.get_by_test_id("live-latency").inner_text().strip()
    return result


def sign_in(page, base_url: str, username: str = "therapist", with_3d_view: bool = False) -> None:
    if not with_3d_view:
        page.route("**/viewer/**", lambda route: route.abort())  # the charts alone: no 3D view
    page.goto(f"{base_url}/login")
    page.get_by_test_id("login-username").fill(username)
    page.get_by_test_id("login-password").fill(DEMO_PASSWORD)
    page.get_by_test_id("login-submit").click()
    page.wait_for_url(re.compile(r".*/patients$"), timeout=10_000)


def _with_3d_view(browser, base_url: str, session_id: int, seconds: float) -> dict:
    """The same page with its 3D view (viser, software WebGL in headless Chromium), in the same renderer."""
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        sign_in(page, base_url, with_3d_view=True)
        page.goto(f"{base_url}/sessions/{session_id}")
        page.frame_locator('[data-testid="viewer-frame"]').locator("canvas").first.wait_for(timeout=30_000)
        wait_samples(page, int(30 * FAST_RATE_HZ), timeout=120)  # well past the 3D view's start-up
        return measure(page, seconds)
    finally:
        context.close()


def run(seconds: float = 10.0) -> dict:
    if reason := unavailable():
        return {"skipped": reason}
    with platform_and_browser() as (stack, browser, tmp):
        with fast_device(stack.zenoh_endpoint, tmp / "fast") as procs:
            wait_online(stack, FAST_DEVICE, procs)
            context = browser.new_context(viewport=VIEWPORT)
            page = context.new_page()
            sign_in(page, stack.url)
            session_id = start_session(stack, FAST_DEVICE)
            try:
                result = measure_session_page(page, stack.url, session_id, seconds)
                context.close()
                result["window_20s_with_3d_view"] = _with_3d_view(browser, stack.url, session_id, seconds)
                return result
            finally:
                stop_session(stack, session_id)
