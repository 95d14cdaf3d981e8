"""Accessibility in a real browser: every page checked by axe-core (WCAG 2.1 A and AA rules and axe's best
practices), and a session started, watched and stopped with the keyboard alone, every focus visible."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from benchmarks import live_dashboard as bench
from benchmarks.stack import DEMO_PASSWORD, ROOT, Stack
from tests.e2e.helpers import sign_in, wait_for

pytestmark = pytest.mark.e2e

AXE_SCRIPT = ROOT / "frontend" / "node_modules" / "axe-core" / "axe.min.js"
AXE_RULES = ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa", "best-practice"]
# the 3D view is viser's own page (its canvas and panels), not the dashboard's
_AXE_RUN = """async (rules) => {
  const result = await axe.run(document, {exclude: [["iframe"]], runOnly: {type: "tag", values: rules}});
  return result.violations.map((v) => ({rule: v.id, impact: v.impact, help: v.help,
    where: v.nodes.slice(0, 3).map((n) => n.target.join(" "))}));
}"""


def _violations(page) -> list[dict]:
    if not AXE_SCRIPT.exists():
        pytest.fail("axe-core is missing: `cd frontend && npm ci` (make test installs it)", pytrace=False)
    page.add_script_tag(path=str(AXE_SCRIPT))
    return page.evaluate(_AXE_RUN, AXE_RULES)


def _check(page, name: str, found: dict) -> None:
    page.locator("main h1").first.wait_for(timeout=10_000)
    found[name] = _violations(page)


def test_every_page_passes_axe(stack: Stack, page, tmp_path: Path):
    found: dict[str, list[dict]] = {}
    page.goto(f"{stack.url}/login")
    _check(page, "/login", found)
    sign_in(stack, page, username="clinician", without_3d_view=True)
    page.get_by_test_id("patients-table").locator("tbody tr").first.wait_for()
    _check(page, "/patients", found)
    with stack.client("clinician") as client:
        preset = client.post("/api/v1/patients/1/presets", json={"name": "Accessibility check", "controller": "tpi",
                                                                "params": {"R_a": 6.0}, "note": ""})
        assert preset.status_code == 201, preset.text
    for path in ("/patients/1", f"/presets/{preset.json()['id']}", "/sessions", "/sessions/new", "/no-such-page"):
        page.goto(f"{stack.url}{path}")
        page.wait_for_load_state("networkidle")
        _check(page, path, found)
    with stack.client("clinician") as client:  # out of the other tests' preset lists
        client.patch(f"/api/v1/presets/{preset.json()['id']}", json={"archived": True}).raise_for_status()

    session_id = bench.start_session(stack, "pvsed-1")
    try:
        page.goto(f"{stack.url}/sessions/{session_id}")
        page.get_by_test_id("chart-angles").locator("canvas").first.wait_for(timeout=15_000)
        _check(page, "/sessions/{id} (live)", found)
    finally:
        bench.stop_session(stack, session_id)
    page.goto(f"{stack.url}/sessions/{session_id}")
    page.get_by_test_id("session-summary-table").wait_for(timeout=15_000)
    _check(page, "/sessions/{id} (review)", found)

    (tmp_path / "axe.json").write_text(json.dumps(found, indent=2))
    assert not any(found.values()), json.dumps({k: v for k, v in found.items() if v}, indent=2)


def _focused(page) -> dict:
    return page.evaluate("""() => {
      const e = document.activeElement;
      const style = getComputedStyle(e);
      return {tag: e.tagName.toLowerCase(), testid: e.dataset.testid || "", text: (e.innerText || "").trim().slice(0, 40),
              control: e.tabIndex >= 0, outline: style.outlineStyle !== "none" && parseFloat(style.outlineWidth) >= 2};
    }""")


def _tab_to(page, matches, what: str, limit: int = 60, key: str = "Tab") -> dict:
    """Press Tab (or ``key``) until the focused element satisfies ``matches``; each focus on the way must be
    visible."""
    for _ in range(limit):
        page.keyboard.press(key)
        focused = _focused(page)
        if focused["control"] and focused["tag"] != "iframe":
            assert focused["outline"], f"no visible focus on {focused}"
        if matches(focused):
            return focused
    raise AssertionError(f"{what} is not reachable with Tab ({limit} presses)")


def _wait_heading_focused(page) -> None:
    """A new page moves the focus to its heading (a screen reader announces it; Tab goes on from there)."""
    wait_for(lambda: _focused(page)["tag"] == "h1", 10, "the focus on the new page's heading")


def test_a_session_can_be_run_with_the_keyboard_alone(stack: Stack, page, tmp_path: Path):
    page.route("**/viewer/**", lambda route: route.abort())
    page.goto(f"{stack.url}/login")
    page.locator("main h1").first.wait_for()
    wait_for(lambda: _focused(page)["testid"] == "login-username", 5, "the focus in the username field")
    page.keyboard.type("therapist")
    _tab_to(page, lambda f: f["testid"] == "login-password", "the password field")
    page.keyboard.type(DEMO_PASSWORD)
    page.keyboard.press("Enter")
    page.wait_for_url("**/patients", timeout=10_000)

    # a page opened from a bookmark: the first Tab offers the skip link, which jumps over the navigation
    page.goto(f"{stack.url}/patients")
    page.get_by_test_id("patients-table").wait_for()
    page.keyboard.press("Tab")
    assert _focused(page)["text"] == "Skip to content", "the first Tab offers the skip link"
    page.keyboard.press("Enter")
    assert page.evaluate("document.activeElement.id") == "main"
    page.keyboard.press("Tab")
    assert page.evaluate("document.getElementById('main').contains(document.activeElement)")
    page.locator("main h1").first.focus()

    # from the page's heading, back up to the navigation; it leads to the new-session form
    _tab_to(page, lambda f: f["tag"] == "a" and f["text"] == "New session", "the New session link", key="Shift+Tab")
    page.keyboard.press("Enter")
    page.wait_for_url("**/sessions/new")
    _wait_heading_focused(page)
    _tab_to(page, lambda f: f["testid"] == "new-session-patient", "the patient list")
    page.keyboard.press("ArrowDown")  # the first patient
    device = page.get_by_test_id("new-session-device")
    wait_for(lambda: "pvsed-1" in device.inner_text(), 10, "the simulator in the device list")
    _tab_to(page, lambda f: f["testid"] == "start-session", "the Start session button")
    page.screenshot(path=str(tmp_path / "keyboard-new-session.png"), full_page=True)
    page.keyboard.press("Enter")
    page.wait_for_url(re.compile(r"/sessions/\d+$"), timeout=10_000)
    _wait_heading_focused(page)
    assert page.get_by_test_id("session-status").inner_text().strip().lower() == "running"

    # the live page: the E-stop is among the first controls; Stop is next to it
    _tab_to(page, lambda f: f["testid"] == "estop-session", "the E-stop", limit=20)
    page.keyboard.press("Shift+Tab")
    assert _focused(page)["testid"] == "stop-session"
    page.screenshot(path=str(tmp_path / "keyboard-live.png"), full_page=True)
    page.keyboard.press("Enter")
    wait_for(lambda: page.get_by_test_id("session-status").inner_text().strip().lower() != "running", 15,
             "the session to stop")


def test_the_admin_pages_pass_axe(stack: Stack, page, tmp_path: Path):
    found: dict[str, list[dict]] = {}
    sign_in(stack, page, username="admin", without_3d_view=True)
    for path in ("/admin/users", "/admin/devices", "/admin/audit"):
        page.goto(f"{stack.url}{path}")
        page.wait_for_load_state("networkidle")
        _check(page, path, found)
    (tmp_path / "axe-admin.json").write_text(json.dumps(found, indent=2))
    assert not any(found.values()), json.dumps({k: v for k, v in found.items() if v}, indent=2)
