"""How soon the dashboard's pages show something on localhost, in headless Chromium: the browser's first
contentful paint and the moment the page's own heading is in place (its data fetched and drawn), per page,
each load in a new browser context (an empty HTTP cache, as a clinician's first visit) and again in the same
context (the cache warm, as every later visit). The goal (the dashboard issue): first paint ≤ 1 s.

Figures are milliseconds from the navigation's start (``performance.timeOrigin``), median and max over
``repeats`` loads. ``python -m benchmarks --only first_paint``; ``tests/e2e/test_first_paint.py`` runs the
same measurement with fewer loads and writes it as a JSON artifact.
"""

from __future__ import annotations

import statistics
import time

from benchmarks.browser import VIEWPORT, platform_and_browser, unavailable
from benchmarks.live_dashboard import start_session, stop_session
from benchmarks.stack import DEMO_PASSWORD, Stack

GOAL_MS = 1000.0

# the page's heading rendered: the app has fetched what the page needs and drawn it
_HEADING_SHOWN = "() => { const h = document.querySelector('main h1'); return h && h.textContent ? performance.now() : 0; }"
_FIRST_PAINT = """() => {
  const fcp = performance.getEntriesByName('first-contentful-paint')[0];
  const nav = performance.getEntriesByType('navigation')[0];
  return {fcp: fcp ? fcp.startTime : null, dom_content_loaded: nav ? nav.domContentLoadedEventEnd : null};
}"""


def _load(page, url: str) -> dict[str, float]:
    page.goto(url)
    heading = page.wait_for_function(_HEADING_SHOWN, polling="raf", timeout=15_000).json_value()
    marks = page.evaluate(_FIRST_PAINT)
    return {"first_contentful_paint": marks["fcp"], "heading_shown": heading,
            "dom_content_loaded": marks["dom_content_loaded"]}


def _stats(loads: list[dict[str, float]]) -> dict:
    out: dict = {"loads": len(loads)}
    for key in ("first_contentful_paint", "heading_shown", "dom_content_loaded"):
        values = [load[key] for load in loads if load[key] is not None]
        out[key] = {"median": round(statistics.median(values), 1), "max": round(max(values), 1)} if values else None
    return out


def measure(browser, stack: Stack, pages: dict[str, str], repeats: int) -> dict:
    """``pages``: name → path. Signs in once (the token in the new contexts' storage), then loads each page
    ``repeats`` times cold (a new context each) and ``repeats`` times warm (one context)."""
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.goto(f"{stack.url}/login")
    page.get_by_test_id("login-username").fill("clinician")
    page.get_by_test_id("login-password").fill(DEMO_PASSWORD)
    page.get_by_test_id("login-submit").click()
    page.wait_for_url("**/patients", timeout=10_000)
    signed_in = context.storage_state()
    context.close()

    result: dict = {"goal_first_paint_ms": GOAL_MS}
    for name, path in pages.items():
        cold = []
        for _ in range(repeats):
            context = browser.new_context(viewport=VIEWPORT, storage_state=signed_in)
            context.route("**/viewer/**", lambda route: route.abort())  # the 3D view loads after first paint
            cold.append(_load(context.new_page(), f"{stack.url}{path}"))
            context.close()
        context = browser.new_context(viewport=VIEWPORT, storage_state=signed_in)
        context.route("**/viewer/**", lambda route: route.abort())
        page = context.new_page()
        page.goto(f"{stack.url}{path}")  # fills the cache
        warm = [_load(page, f"{stack.url}{path}") for _ in range(repeats)]
        context.close()
        result[name] = {"path": path, "cold_cache": _stats(cold), "warm_cache": _stats(warm)}
    return result


def ended_session(stack: Stack) -> int:
    """A short session on the launcher's PVSED simulator, stopped, for the review page."""
    session_id = start_session(stack, "pvsed-1")
    time.sleep(2.0)
    stop_session(stack, session_id)
    return session_id


def pages_of(session_id: int) -> dict[str, str]:
    return {"login": "/login", "patients": "/patients", "patient": "/patients/1", "new_session": "/sessions/new",
            "session_review": f"/sessions/{session_id}"}


def run(repeats: int = 5) -> dict:
    if reason := unavailable():
        return {"skipped": reason}
    with platform_and_browser() as (stack, browser, _):
        return measure(browser, stack, pages_of(ended_session(stack)), repeats)
