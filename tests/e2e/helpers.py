"""Steps the browser tests share."""

from __future__ import annotations

import time

from benchmarks.stack import DEMO_PASSWORD, Stack


def sign_in(stack: Stack, page, username: str = "therapist", without_3d_view: bool = False) -> None:
    """Sign in through the login page and land on the patient list. ``without_3d_view``: the viewer's page is
    not loaded (a test about something else spares the CPU)."""
    if without_3d_view:
        page.route("**/viewer/**", lambda route: route.abort())
    page.goto(f"{stack.url}/login")
    page.get_by_test_id("login-username").fill(username)
    page.get_by_test_id("login-password").fill(DEMO_PASSWORD)
    page.get_by_test_id("login-submit").click()
    page.wait_for_url("**/patients", timeout=10_000)


def wait_for(predicate, timeout: float, what: str):
    """The first true value of ``predicate()``, polled every 0.1 s; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
