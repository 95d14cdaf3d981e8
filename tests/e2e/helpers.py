"""Steps the browser tests share."""

from __future__ import annotations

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
