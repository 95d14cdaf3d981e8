"""Steps the browser tests share."""

from __future__ import annotations

from benchmarks.stack import DEMO_PASSWORD, Stack
from tests.polling import wait_for

__all__ = ["choose_patient_and_device", "sign_in", "wait_for"]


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


def choose_patient_and_device(page, device_id: str, what: str) -> None:
    """On the new-session page: the first patient, then ``device_id`` once the list shows it (``what``: the
    device in words, for the timeout's message)."""
    page.get_by_test_id("new-session-patient").select_option(index=1)
    device = page.get_by_test_id("new-session-device")
    wait_for(lambda: device_id in device.inner_text(), 10, f"{what} in the device list")
    device.select_option(device_id)
