"""The dashboard in a real browser: sign in, start a session on the simulator, watch it, stop it, find it."""

from __future__ import annotations

import re
import time

import pytest

from tests.stack import DEMO_PASSWORD, Stack

pytestmark = pytest.mark.e2e


def _samples(page) -> int:
    return page.evaluate("window.__rehab ? window.__rehab.samplesReceived : 0")


def _wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def test_a_wrong_password_is_refused_with_a_message(stack: Stack, page):
    page.goto(f"{stack.url}/login")
    page.get_by_test_id("login-username").fill("therapist")
    page.get_by_test_id("login-password").fill("not-the-password")
    page.get_by_test_id("login-submit").click()
    page.get_by_text("Incorrect username or password").wait_for(timeout=5000)
    assert page.url.endswith("/login")


def test_sign_in_start_watch_stop_and_find_the_session(stack: Stack, page, tmp_path):
    page.goto(f"{stack.url}/login")
    page.get_by_test_id("login-username").fill("therapist")
    page.get_by_test_id("login-password").fill(DEMO_PASSWORD)
    page.get_by_test_id("login-submit").click()
    page.wait_for_url("**/patients", timeout=10_000)
    page.get_by_test_id("patients-table").get_by_text("P-0001").wait_for()

    page.goto(f"{stack.url}/sessions/new")
    page.get_by_test_id("new-session-patient").select_option(index=1)
    device = page.get_by_test_id("new-session-device")
    _wait_for(lambda: "pvsed-1" in device.inner_text(), 10, "the simulator in the device list")
    page.get_by_test_id("start-session").click()
    page.wait_for_url(re.compile(r"/sessions/\d+$"), timeout=10_000)
    session_url = page.url

    # the plots change: live samples keep arriving and the charts are drawn
    page.get_by_test_id("chart-angles").locator("canvas").first.wait_for(timeout=10_000)
    _wait_for(lambda: _samples(page) > 200, 10, "live samples")
    first = _samples(page)
    time.sleep(1.0)
    assert _samples(page) > first + 200, "live stream stalled"
    assert page.get_by_test_id("session-status").inner_text().strip().lower() == "running"
    assert page.get_by_test_id("current-mode").inner_text().strip()

    # the 3D view changes: the viser client connects through the proxy and the arm moves
    frame = page.get_by_test_id("viewer-frame")
    frame.wait_for(timeout=10_000)
    viewer = page.frame_locator('[data-testid="viewer-frame"]')
    viewer.locator("canvas").first.wait_for(timeout=20_000)
    time.sleep(2.0)
    shot_a = frame.screenshot()
    time.sleep(1.0)
    shot_b = frame.screenshot()
    (tmp_path / "viewer-a.png").write_bytes(shot_a)
    assert shot_a != shot_b, "the 3D view did not change over one second"

    page.get_by_test_id("stop-session").click()
    _wait_for(lambda: page.get_by_test_id("session-status").inner_text().strip().lower() == "stopped", 10,
              "the stopped status")

    page.goto(f"{stack.url}/sessions")
    table = page.get_by_test_id("sessions-table")
    session_id = session_url.rstrip("/").rsplit("/", 1)[-1]
    table.get_by_role("link", name=f"#{session_id}").or_(table.get_by_text(f"#{session_id}")).first.wait_for(
        timeout=10_000)
