"""The live 3D view can be paused (the charts then have the CPU to themselves) and shown again; the choice is
kept in the browser across page loads. The viewer's own page is not loaded (its requests are refused): this is
about the dashboard's iframe, not viser's drawing."""

from __future__ import annotations

import pytest

from benchmarks import live_dashboard as bench
from benchmarks.stack import Stack
from tests.e2e.helpers import sign_in

pytestmark = pytest.mark.e2e


def test_the_live_3d_view_pauses_and_comes_back(stack: Stack, page, tmp_path):
    sign_in(stack, page, without_3d_view=True)
    session_id = bench.start_session(stack, "pvsed-1")
    try:
        page.goto(f"{stack.url}/sessions/{session_id}")
        toggle = page.get_by_test_id("viewer-toggle")
        page.get_by_test_id("viewer-frame").wait_for(timeout=10_000)
        assert toggle.inner_text() == "Pause 3D view" and toggle.get_attribute("aria-pressed") == "false"

        toggle.click()
        page.get_by_test_id("viewer-paused").wait_for()
        assert page.get_by_test_id("viewer-frame").count() == 0
        assert toggle.inner_text() == "Show 3D view" and toggle.get_attribute("aria-pressed") == "true"
        page.get_by_test_id("chart-angles").locator("canvas").first.wait_for(timeout=10_000)
        page.screenshot(path=str(tmp_path / "live-3d-paused.png"), full_page=True)

        page.reload()  # kept in this browser
        page.get_by_test_id("viewer-paused").wait_for(timeout=10_000)
        assert page.get_by_test_id("viewer-frame").count() == 0

        page.get_by_test_id("viewer-toggle").click()
        page.get_by_test_id("viewer-frame").wait_for(timeout=10_000)
        assert page.get_by_test_id("viewer-paused").count() == 0
        assert page.evaluate("localStorage.getItem('rehab.view3d.paused')") is None
    finally:
        bench.stop_session(stack, session_id)
