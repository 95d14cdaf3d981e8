"""Two browser contexts on one live session: the therapist who runs it, and a remote therapist signed in
separately who forces the assistance mode and changes a parameter (a refused value shown at its field first).
Both see each change and its event; the first pauses and resumes the session, and an E-stop from the first
ends it faulted on both pages."""

from __future__ import annotations

import re
import time

import pytest

from benchmarks.stack import DEMO_PASSWORD, Stack
from tests.e2e.helpers import choose_patient_and_device, sign_in, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]  # two browser pages on a shared machine

LABELS = {"patient_in_charge": "Patient in charge", "cooperation": "Cooperation", "robot_in_charge": "Robot in charge"}



def _context_page(browser, errors: list[str], name: str):
    context = browser.new_context(viewport={"width": 1200, "height": 850})
    page = context.new_page()
    page.on("pageerror", lambda exc: errors.append(f"{name}: {exc}"))
    return context, page


def _remote_therapist(stack: Stack) -> tuple[str, int]:
    """A second therapist account (the demo clinic has one), created by the admin: its name and id."""
    username = f"remote-therapist-{time.monotonic_ns() % 1_000_000}"
    with stack.client("admin") as admin:
        response = admin.post("/api/v1/users", json={"username": username, "full_name": "Remote Therapist",
                                                     "role": "therapist", "password": DEMO_PASSWORD})
        assert response.status_code == 201, response.text
    return username, response.json()["id"]


def _shows_mode(page, mode: str) -> bool:
    """The page shows `mode` forced: the selector, the current mode, the forced_mode event, the band's label."""
    if page.get_by_test_id("mode-select").input_value() != mode:
        return False
    if page.get_by_test_id("current-mode").get_attribute("data-mode") != mode:
        return False
    events = page.get_by_test_id("events-list").locator("li.event-forced_mode")
    if not events.count() or f"set to {mode}" not in events.first.inner_text():
        return False
    labels = page.get_by_test_id("mode-band").locator(f'.mode-block[data-mode="{mode}"] .mode-label')
    return any(LABELS[mode] in labels.nth(i).inner_text() for i in range(labels.count()))


def test_a_remote_therapist_forces_the_mode_and_both_see_the_e_stop(stack: Stack, browser, tmp_path):
    errors: list[str] = []
    context_a, at_device = _context_page(browser, errors, "therapist")
    context_b, remote = _context_page(browser, errors, "remote")
    try:
        # the therapist starts a session from the new-session page
        sign_in(stack, at_device, without_3d_view=True)
        at_device.goto(f"{stack.url}/sessions/new")
        choose_patient_and_device(at_device, "pvsed-1", "the simulator")
        at_device.get_by_test_id("start-session").click()
        at_device.wait_for_url(re.compile(r"/sessions/\d+$"), timeout=10_000)
        session_url = at_device.url

        # the remote therapist, signed in on their own, opens the same session
        remote_user, remote_id = _remote_therapist(stack)
        sign_in(stack, remote, remote_user, without_3d_view=True)
        remote.goto(session_url)
        for page in (at_device, remote):
            page.get_by_test_id("chart-angles").locator("canvas").first.wait_for(timeout=15_000)
            wait_for(lambda p=page: p.get_by_test_id("current-mode").get_attribute("data-mode") in LABELS, 15,
                      "the current mode")
            assert page.get_by_test_id("mode-select").input_value() == "auto"
        # each page draws its own stream: both show a latency next to the connection state, and the safety line
        for page in (at_device, remote):
            wait_for(lambda p=page: p.get_by_test_id("live-latency").is_visible(), 10, "the latency figure")
            wait_for(lambda p=page: p.get_by_test_id("safety-device").inner_text() == "Device active", 10,
                     "the device's status on the safety line")
            assert page.get_by_test_id("safety").get_attribute("data-level") == "ok"
            assert "ticks at the device's limits" in page.get_by_test_id("safety-details").inner_text()

        # the remote therapist forces a mode the law is not in now
        now = remote.get_by_test_id("current-mode").get_attribute("data-mode")
        forced = "patient_in_charge" if now == "robot_in_charge" else "robot_in_charge"
        remote.get_by_test_id("mode-select").select_option(forced)
        for page in (remote, at_device):
            wait_for(lambda p=page: _shows_mode(p, forced), 20, f"{forced} on both pages")
        at_device.screenshot(path=str(tmp_path / "therapist-mode-forced.png"), full_page=True)
        remote.screenshot(path=str(tmp_path / "remote-mode-forced.png"), full_page=True)
        event = remote.get_by_test_id("events-list").locator("li.event-forced_mode").first.inner_text()
        assert "(was auto)" in event, event
        session_id = session_url.rstrip("/").rsplit("/", 1)[-1]
        with stack.client("admin") as admin:  # and the audit trail says who forced it
            entries = admin.get("/api/v1/audit", params={"action": "session.set_mode", "entity_id": session_id}).json()
        assert [e["user_id"] for e in entries["items"]] == [remote_id], entries

        # the remote therapist changes a parameter: a value the device cannot take is refused at its field, then
        # a valid one is pending until the runtime acknowledges it, and both pages show it and its event
        panel = remote.get_by_test_id("live-params")
        panel.locator(":scope > summary").click()
        panel.locator("summary", has_text="Advanced tuning").click()  # k_max is a tuning parameter
        k_max = remote.get_by_test_id("param-k_max")
        k_max.fill("400")
        remote.get_by_test_id("live-params-apply").click()
        field_error = remote.locator(".field", has=k_max).locator(".field-error")
        wait_for(lambda: "maximum stiffness" in field_error.inner_text(), 15, "the device's limit at k_max")
        assert k_max.get_attribute("aria-invalid") == "true"
        remote.get_by_test_id("live-params-revert").click()
        r_a = remote.get_by_test_id("param-R_a")
        r_a.fill("7")
        remote.get_by_test_id("live-params-apply").click()
        message = remote.get_by_test_id("live-params-msg")
        wait_for(lambda: "acknowledged by the runtime" in message.inner_text(), 15, "the runtime's ack")
        assert "5° → 7°" in message.inner_text(), message.inner_text()
        for page in (remote, at_device):
            changed = page.get_by_test_id("events-list").locator("li.event-params_changed")
            wait_for(lambda c=changed: c.count() and "R_a = " in c.first.inner_text(), 15, "the params_changed event")
        at_device.get_by_test_id("live-params").locator(":scope > summary").click()
        wait_for(lambda: at_device.get_by_test_id("param-R_a").input_value() == "7", 10,
                 "the therapist's form showing the remote change")
        remote.screenshot(path=str(tmp_path / "remote-params-changed.png"), full_page=True)

        # the therapist pauses and resumes; the remote page follows
        at_device.get_by_test_id("pause-session").click()
        for page in (at_device, remote):
            wait_for(lambda p=page: p.get_by_test_id("session-status").inner_text().strip().lower() == "paused", 15,
                     "the paused status")
            wait_for(lambda p=page: p.get_by_test_id("pause-session").inner_text() == "Resume", 5, "a Resume button")
        at_device.get_by_test_id("pause-session").click()
        for page in (at_device, remote):
            wait_for(lambda p=page: p.get_by_test_id("session-status").inner_text().strip().lower() == "running", 15,
                     "the running status again")
            # the clicking page shows "Resuming…" until its own request returns, which may come after the event
            wait_for(lambda p=page: p.get_by_test_id("pause-session").inner_text() == "Pause", 5, "a Pause button")

        # E-stop from the therapist's page: both pages end on the faulted session
        at_device.get_by_test_id("estop-session").click()
        for page in (at_device, remote):
            wait_for(lambda p=page: p.get_by_test_id("session-status").inner_text().strip().lower() == "faulted",
                      15, "the faulted status")
            banner = page.get_by_role("alert").filter(has_text="ended with a fault")
            banner.wait_for(timeout=10_000)
            assert "E-stop" in banner.inner_text(), banner.inner_text()
            kinds = [k.lower() for k in page.get_by_test_id("events-list").locator("li .event-kind").all_inner_texts()]
            assert "estop" in kinds and "forced mode" in kinds, kinds
        at_device.screenshot(path=str(tmp_path / "therapist-estop.png"), full_page=True)
        remote.screenshot(path=str(tmp_path / "remote-estop.png"), full_page=True)
    finally:
        context_a.close()
        context_b.close()
        with stack.client("therapist") as client:  # ready the device for the next test: no session, no latched stop
            running = client.get("/api/v1/sessions", params={"device_id": "pvsed-1", "status": ["running", "paused"]})
            for session in running.json()["items"]:  # only when a check above failed before the E-stop
                client.post(f"/api/v1/sessions/{session['id']}/stop")
            client.post("/api/v1/devices/pvsed-1/reset")
    assert not errors, f"uncaught errors in the pages: {errors}"
