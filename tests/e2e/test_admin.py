"""The administrator's pages in a real browser: accounts (create, role, deactivate, password, unlock after a
lockout), the device register (a bus device registered from its row, one registered by hand, edited, retired)
and the audit log filtered by action prefix, kept in the address. A second browser context signed in as the new
user sees no admin navigation and a clear refusal on /admin/…. Full-page screenshots of each page are saved in
the test's tmp_path (``admin-users.png``, ``admin-devices.png``, ``admin-audit.png``, ``admin-refused.png``)."""

from __future__ import annotations

import re
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from benchmarks.stack import DEMO_PASSWORD, ROOT, Stack
from tests.controllers.runtime.bus_rig import terminate
from tests.e2e.helpers import sign_in, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]

BUS_DEVICE = "mock-unregistered-1"


def _login_attempt(page, username: str, password: str) -> int:
    page.get_by_test_id("login-username").fill(username)
    page.get_by_test_id("login-password").fill(password)
    with page.expect_response("**/api/v1/auth/login") as answer:
        page.get_by_test_id("login-submit").click()
    return answer.value.status


def _row(page, table: str, text: str):
    return page.get_by_test_id(table).locator("tbody tr", has_text=text)


def _user_id(table, username: str) -> str:
    """The new user's id, from the Entity column ("user N") of its user.create row."""
    created = table.locator("tbody tr", has_text="user.create").filter(has_text=username).first
    created.wait_for(timeout=10_000)
    return created.locator("td:nth-child(4)").inner_text().strip().split()[-1]


def _actions(rows) -> list[str]:
    """The Action column of audit rows, newest first."""
    return [a.strip() for a in rows.locator("td:nth-child(3)").all_inner_texts()]


@pytest.fixture
def bus_device(stack: Stack, tmp_path: Path) -> Iterator[str]:
    """A mock device node on the stack's bus that the clinic has not registered (no runtime: cheap). Retired
    afterwards if a test registered it, so that the session's other tests see the register as it was."""
    log = open(tmp_path / "mock-device.log", "wb")
    proc = subprocess.Popen([sys.executable, "-m", "devices.sim", "mock", "--id", BUS_DEVICE, "--rate", "20", "--mode",
                             "client", "--connect", stack.zenoh_endpoint, "--log-level", "WARNING"],
                            cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    try:
        with stack.client("admin") as client:
            def online():
                assert proc.poll() is None, (tmp_path / "mock-device.log").read_text()
                return any(d["device_id"] == BUS_DEVICE and d["online"] for d in client.get("/api/v1/devices").json())
            wait_for(online, 30, f"{BUS_DEVICE} on the bus")
        yield BUS_DEVICE
    finally:
        terminate(proc, timeout=10)
        log.close()
        with stack.client("admin") as client:
            if client.get(f"/api/v1/devices/{BUS_DEVICE}").json().get("registered"):
                client.patch(f"/api/v1/devices/{BUS_DEVICE}", json={"retired": True}).raise_for_status()


def test_an_admin_manages_accounts_unlocks_a_lockout_and_reads_it_in_the_audit_log(stack: Stack, page, browser,
                                                                                     tmp_path):
    username = f"nurse-{uuid.uuid4().hex[:6]}"
    sign_in(stack, page, "admin", without_3d_view=True)
    admin_nav = page.get_by_test_id("admin-nav")
    admin_nav.get_by_role("link", name="Users").click()
    page.wait_for_url("**/admin/users")
    heading = page.get_by_role("heading", name="Users", level=1)
    wait_for(lambda: heading.evaluate("h => document.activeElement === h"), 5, "the focus on the page heading")

    # my own account: neither demoted nor deactivated from here, and the page says why
    assert page.get_by_test_id("user-role-admin").is_disabled()
    assert page.get_by_test_id("user-active-admin").is_disabled()
    assert "You cannot disable your own account or remove your own admin role" in page.inner_text("main")

    # create a user: the server's password rule is shown next to the field
    page.get_by_test_id("new-user-toggle").click()
    page.get_by_label("Username").fill(username)
    page.get_by_label("Full name").fill("Nora Nurse")
    page.get_by_label("Role", exact=True).select_option("therapist")
    page.get_by_label("Initial password").fill("short")
    page.get_by_test_id("new-user-save").click()
    password_error = page.locator(".field.has-error", has=page.get_by_label("Initial password")).locator(".field-error")
    password_error.wait_for()
    assert "at least 8 characters" in password_error.inner_text()
    page.screenshot(path=str(tmp_path / "admin-users-new.png"), full_page=True)
    page.get_by_label("Initial password").fill(DEMO_PASSWORD)
    page.get_by_test_id("new-user-save").click()
    page.get_by_test_id("users-msg").get_by_text(f"User {username} (therapist) created").wait_for()
    row = _row(page, "users-table", username)
    assert "Nora Nurse" in row.inner_text()
    assert page.get_by_test_id(f"user-role-{username}").input_value() == "therapist"

    # the same name again: refused by the server, said by the field
    page.get_by_test_id("new-user-toggle").click()
    page.get_by_label("Username").fill(username)
    page.get_by_label("Initial password").fill(DEMO_PASSWORD)
    page.get_by_test_id("new-user-save").click()
    username_error = page.locator(".field.has-error", has=page.get_by_label("Username")).locator(".field-error")
    username_error.get_by_text(f"A user named {username} already exists").wait_for()
    page.get_by_role("button", name="Cancel").click()

    # change the role, deactivate (two steps) and reactivate, reset the password (the server's rule again)
    page.get_by_test_id(f"user-role-{username}").select_option("clinician")
    page.get_by_test_id(f"user-role-save-{username}").click()
    page.get_by_test_id("users-msg").get_by_text(f"{username} is now clinician").wait_for()
    page.get_by_test_id(f"user-active-{username}").click()
    page.get_by_test_id("deactivate-ask-confirm").click()
    page.get_by_test_id("users-msg").get_by_text(f"{username} is deactivated").wait_for()
    assert "deactivated" in page.get_by_test_id(f"user-status-{username}").inner_text()
    page.get_by_test_id(f"user-active-{username}").click()  # "Reactivate"
    page.get_by_test_id("users-msg").get_by_text(f"{username} can sign in again").wait_for()
    page.get_by_test_id(f"user-password-{username}").click()
    page.get_by_label(f"New password for {username}").fill("1234")
    page.get_by_test_id("reset-password-save").click()
    reset_error = page.get_by_test_id("reset-password").locator(".field-error")
    reset_error.get_by_text("at least 8 characters").wait_for()  # the server's words, by the field
    page.get_by_label(f"New password for {username}").fill(DEMO_PASSWORD)
    page.get_by_test_id("reset-password-save").click()
    page.get_by_test_id("users-msg").get_by_text(f"The password of {username} is changed").wait_for()

    # the new user, in a browser of their own: no admin navigation, and /admin/… says who may
    other = browser.new_context(viewport={"width": 1200, "height": 850})
    try:
        theirs = other.new_page()
        sign_in(stack, theirs, username, without_3d_view=True)
        assert theirs.get_by_test_id("admin-nav").count() == 0
        assert theirs.get_by_role("link", name="Audit log").count() == 0
        theirs.goto(f"{stack.url}/admin/users")
        refusal = theirs.get_by_test_id("admin-only")
        refusal.wait_for()
        assert "Only administrators can manage user accounts" in refusal.inner_text()
        assert f"signed in as {username} (clinician)" in refusal.inner_text()
        theirs.goto(f"{stack.url}/admin/audit")
        theirs.get_by_text("Only administrators can read the audit log").wait_for()
        theirs.screenshot(path=str(tmp_path / "admin-refused.png"), full_page=True)

        # five wrong passwords lock the account; then even the right one is refused
        theirs.get_by_test_id("logout").click()
        theirs.wait_for_url("**/login")
        statuses = [_login_attempt(theirs, username, "wrong-password") for _ in range(5)]
        assert statuses == [401] * 4 + [429], statuses
        assert _login_attempt(theirs, username, DEMO_PASSWORD) == 429
        theirs.get_by_test_id("login-error").get_by_text("ask an administrator to unlock it").wait_for()

        # the admin sees the lock and lifts it
        page.reload()
        status = page.get_by_test_id(f"user-status-{username}")
        status.get_by_text("locked until").wait_for()
        page.screenshot(path=str(tmp_path / "admin-users-locked.png"), full_page=True)
        page.get_by_test_id(f"user-unlock-{username}").click()
        page.get_by_test_id("users-msg").get_by_text(f"{username} is unlocked").wait_for()
        assert "locked" not in status.inner_text()
        assert page.get_by_test_id(f"user-unlock-{username}").count() == 0
        page.screenshot(path=str(tmp_path / "admin-users.png"), full_page=True)

        assert _login_attempt(theirs, username, DEMO_PASSWORD) == 200
        theirs.wait_for_url("**/patients")
    finally:
        other.close()

    # the audit log, filtered by the prefix "user.": what was just done, by whom, kept in the address
    admin_nav.get_by_role("link", name="Audit log").click()
    page.wait_for_url("**/admin/audit")
    page.get_by_label("Action").fill("user.")
    page.get_by_test_id("audit-apply").click()
    wait_for(lambda: "action=user." in page.url, 5, "the filter in the address")
    table = page.get_by_test_id("audit-table")
    mine = table.locator("tbody tr", has_text=f"user {_user_id(table, username)}")
    wait_for(lambda: mine.count() >= 6, 10, "the audit rows of the new user")
    actions = _actions(mine)
    # newest first: unlock (admin), lock (the system, after 5 failures), password, reactivate, deactivate, role, create
    assert actions[:7] == ["user.unlock", "user.lock", "user.update", "user.update", "user.update", "user.update",
                           "user.create"], actions
    whos = [w.strip() for w in mine.locator("td:nth-child(2)").all_inner_texts()]
    assert whos[:2] == ["admin", "system"], whos
    assert all(a.startswith("user.") for a in _actions(table.locator("tbody tr")))
    changes = mine.locator("td:nth-child(5)").all_inner_texts()
    assert "role: therapist → clinician" in changes[5], changes
    assert "password: (unchanged) → (changed)" in changes[2], changes
    # the compact line opens onto every field
    created = mine.nth(6).locator("details")
    created.locator("summary").click()
    assert "Nora Nurse" in created.locator("dl").inner_text()
    page.screenshot(path=str(tmp_path / "admin-audit.png"), full_page=True)

    # bookmarked: the same address shows the same filter and rows
    bookmarked = page.url
    page.goto(bookmarked)
    wait_for(lambda: page.get_by_label("Action").input_value() == "user.", 5, "the filter read from the address")
    wait_for(lambda: mine.count() >= 6, 10, "the same rows after reopening the address")
    # narrowed to what the admin did: the system's lock is gone
    page.get_by_label("User", exact=True).select_option(label="admin")
    page.get_by_test_id("audit-apply").click()
    wait_for(lambda: re.search(r"user=\d+", page.url), 5, "the user filter in the address")
    wait_for(lambda: "user.lock" not in _actions(mine) and mine.count() >= 6, 10, "the admin's rows only")
    page.screenshot(path=str(tmp_path / "admin-audit-by-user.png"), full_page=True)


def test_an_admin_registers_a_bus_device_and_a_spare_edits_and_retires(stack: Stack, page, bus_device, tmp_path):
    sign_in(stack, page, "admin", without_3d_view=True)
    page.get_by_test_id("admin-nav").get_by_role("link", name="Devices").click()
    page.wait_for_url("**/admin/devices")
    page.get_by_test_id("device-state-pvsed-1").wait_for()
    assert page.get_by_test_id("device-online-pvsed-1").inner_text() == "online"
    assert page.get_by_test_id("device-state-pvsed-1").inner_text() == "registered"

    # on the bus but not registered: "Register" opens the form with what the bus says
    assert page.get_by_test_id(f"device-state-{bus_device}").inner_text() == "not registered"
    page.get_by_test_id(f"device-register-{bus_device}").click()
    assert page.get_by_test_id("device-form-id").input_value() == bus_device
    assert page.get_by_test_id("device-form-kind").input_value() == "mock"
    page.get_by_label("Location").fill("Workshop")
    page.get_by_label("Serial number").fill("MOCK-0001")
    page.get_by_test_id("device-form-save").click()
    page.get_by_test_id("devices-msg").get_by_text(f"Device {bus_device} is registered").wait_for()
    assert page.get_by_test_id(f"device-state-{bus_device}").inner_text() == "registered"
    assert "MOCK-0001" in _row(page, "devices-table", bus_device).inner_text()

    # a spare device registered by hand (offline); a bad id is refused next to its field
    page.get_by_test_id("register-device-toggle").click()
    page.get_by_label("Device id").fill("spare arm!")
    page.get_by_label("Kind").fill("cable_arm")
    page.get_by_label("Name").fill("Spare cable arm")
    page.get_by_test_id("device-form-save").click()
    page.locator(".field.has-error", has=page.get_by_label("Device id")).locator(".field-error").wait_for()
    page.get_by_label("Device id").fill("spare-arm-1")
    page.get_by_test_id("device-form-save").click()
    page.get_by_test_id("devices-msg").get_by_text("Device spare-arm-1 is registered").wait_for()
    assert page.get_by_test_id("device-online-spare-arm-1").inner_text() == "offline"

    # edit: id and kind are fixed, the record changes
    page.get_by_test_id("device-edit-spare-arm-1").click()
    assert page.get_by_test_id("device-form-id").is_disabled()
    page.get_by_label("Location").fill("Store room")
    page.get_by_test_id("device-form-save").click()
    page.get_by_test_id("devices-msg").get_by_text("Device spare-arm-1 is saved").wait_for()
    assert "Store room" in _row(page, "devices-table", "spare-arm-1").inner_text()
    page.screenshot(path=str(tmp_path / "admin-devices.png"), full_page=True)

    # retire, with a confirmation; a retired device is listed only when asked for
    page.get_by_test_id("device-retire-spare-arm-1").click()
    page.get_by_test_id("retire-ask").get_by_text("can no longer start sessions").wait_for()
    page.get_by_test_id("retire-ask-confirm").click()
    page.get_by_test_id("devices-msg").get_by_text("Device spare-arm-1 is retired").wait_for()
    assert _row(page, "devices-table", "spare-arm-1").count() == 0
    page.get_by_label("Show retired devices").check()
    page.get_by_test_id("device-state-spare-arm-1").wait_for()
    assert page.get_by_test_id("device-state-spare-arm-1").inner_text() == "retired"
    assert "retired=1" in page.url
    page.screenshot(path=str(tmp_path / "admin-devices-retired.png"), full_page=True)

    # and the audit log has all three changes
    page.goto(f"{stack.url}/admin/audit?action=device.")
    table = page.get_by_test_id("audit-table")
    spare = table.locator("tbody tr", has_text="spare-arm-1")
    wait_for(lambda: spare.count() >= 3, 10, "the device audit rows")
    assert _actions(spare)[:3] == ["device.retire", "device.update", "device.register"], _actions(spare)
    assert _actions(table.locator("tbody tr", has_text=bus_device))[:1] == ["device.register"]
