"""A session on the patient's progress charts, and its printable report: run a short session, stop it, find its
point on the patient page, open it from there and look at the review page as it prints."""

from __future__ import annotations

import re

import pytest

from benchmarks.stack import Stack
from tests.e2e.helpers import sign_in, wait_for

pytestmark = pytest.mark.e2e

A4_PX = {"width": 794, "height": 1123}  # A4 at 96 px per inch



def _chart_width(page) -> float:
    return page.get_by_test_id("chart-angles").locator("canvas").first.evaluate("c => c.getBoundingClientRect().width")


def test_a_session_on_the_progress_charts_and_its_printed_report(stack: Stack, page, tmp_path):
    sign_in(stack, page, "therapist", without_3d_view=True)
    with stack.client("therapist") as client:
        patient = next(p for p in client.get("/api/v1/patients").json()["items"] if p["code"] == "P-0001")

    # a short session, started and stopped from the dashboard
    page.goto(f"{stack.url}/sessions/new?patient_id={patient['id']}")
    device = page.get_by_test_id("new-session-device")
    wait_for(lambda: "pvsed-1" in device.inner_text(), 10, "the simulator in the device list")
    device.select_option("pvsed-1")
    page.get_by_test_id("new-session-task").fill("elbow flexion-extension, 10 repetitions")
    page.get_by_test_id("start-session").click()
    page.wait_for_url(re.compile(r"/sessions/\d+$"), timeout=10_000)
    session_id = int(page.url.rstrip("/").rsplit("/", 1)[-1])
    wait_for(lambda: page.evaluate("window.__rehab.samplesReceived") > 1500, 15, "a few seconds of live samples")
    page.get_by_test_id("stop-session").click()
    wait_for(lambda: page.get_by_test_id("session-status").inner_text().strip().lower() == "stopped", 10,
              "the stopped status")
    page.get_by_test_id("session-summary-table").wait_for(timeout=15_000)

    # the patient page's progress charts have the session's point
    page.goto(f"{stack.url}/patients/{patient['id']}")
    progress = page.get_by_test_id("progress")
    for chart in ("progress-deviation-deg", "progress-stiffness-tpi", "progress-pic", "progress-rom"):
        figure = progress.get_by_test_id(chart)
        figure.locator("canvas").wait_for(timeout=10_000)
        assert str(session_id) in figure.get_attribute("data-sessions").split(","), chart
    assert "°" in progress.get_by_test_id("progress-deviation-deg").inner_text()
    assert "N·m/rad" in progress.get_by_test_id("progress-stiffness-tpi").inner_text()
    assert "TPI" in progress.get_by_test_id("progress-key").inner_text()
    progress.locator("details.progress-table summary").click()
    row = progress.get_by_test_id("progress-table").locator("tbody tr", has=page.get_by_role(
        "link", name=f"#{session_id}", exact=True))
    assert re.search(r"\d+\.\d°", row.inner_text()), row.inner_text()  # its mean deviation, in degrees
    progress.screenshot(path=str(tmp_path / "progress.png"))

    # its point is the newest, at the right: the legend names the session under the pointer, a click opens it
    over = progress.get_by_test_id("progress-deviation-deg").locator(".u-over")
    box = over.bounding_box()
    over.hover(position={"x": box["width"] - 3, "y": box["height"] / 2})
    legend = progress.get_by_test_id("progress-deviation-deg").locator(".u-legend")
    wait_for(lambda: f"#{session_id} ·" in legend.inner_text(), 5, "the session's label in the legend")
    over.click(position={"x": box["width"] - 3, "y": box["height"] / 2})
    page.wait_for_url(re.compile(rf"/sessions/{session_id}$"), timeout=10_000)

    # the review prints as a report: at the paper's width, without navigation, buttons or the 3D view
    page.get_by_test_id("session-summary-table").wait_for(timeout=15_000)
    page.get_by_test_id("chart-angles").locator("canvas").first.wait_for(timeout=15_000)
    assert page.get_by_test_id("session-print").is_visible()
    screen_width = _chart_width(page)
    page.set_viewport_size(A4_PX)
    page.emulate_media(media="print")
    wait_for(lambda: _chart_width(page) <= 700, 5, "the charts drawn at the paper's width")
    for hidden in (".app-header", '[data-testid="session-print"]', '[data-testid="session-export"]', ".crumbs"):
        assert page.locator(hidden).is_hidden(), hidden
    assert page.get_by_test_id("report-head").is_visible()
    assert "Therapy session report" in page.get_by_test_id("report-head").inner_text()
    facts = page.get_by_test_id("session-facts").inner_text()
    assert "P-0001" in facts and "pvsed-1" in facts and "Demo Patient" not in page.locator("main").inner_text()
    assert page.get_by_test_id("session-summary-table").is_visible()
    assert page.get_by_test_id("events-list").locator("li").count() >= 2
    page.screenshot(path=str(tmp_path / "report-print.png"), full_page=True)
    pdf = page.pdf(path=str(tmp_path / "report.pdf"), format="A4", print_background=True)
    assert pdf.startswith(b"%PDF") and len(pdf) > 20_000

    # and the screen comes back as it was
    page.emulate_media(media="screen")
    page.set_viewport_size({"width": 1200, "height": 850})
    wait_for(lambda: abs(_chart_width(page) - screen_width) < 2, 5, "the charts at the screen's width again")
    assert page.locator(".app-header").is_visible() and page.get_by_test_id("report-head").is_hidden()
