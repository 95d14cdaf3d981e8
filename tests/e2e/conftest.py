"""Browser tests: the launcher's whole platform on free ports, driven by Debian's headless Chromium."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from benchmarks.browser import CHROMIUM, VIEWPORT, launch
from benchmarks.stack import ROOT, Stack, start_stack



def _platform(tmp_path_factory: pytest.TempPathFactory, name: str, devices: tuple[str, ...] = ("pvsed-1",),
              ready_s: float = 30.0) -> Iterator[Stack]:
    """The launcher's platform with the built dashboard, its devices ready; it must stop cleanly."""
    if not (ROOT / "frontend" / "dist" / "index.html").exists():
        pytest.fail("the dashboard is not built: run `make frontend` (make test builds it)", pytrace=False)
    running = start_stack(tmp_path_factory.mktemp(name), devices=devices)
    try:
        running.wait_devices_ready(ready_s)
        yield running
    finally:
        assert running.stop() == 0, running.log()


@pytest.fixture(scope="package")  # gone before the fault and validation tests run
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    yield from _platform(tmp_path_factory, "e2e")


@pytest.fixture(scope="module")  # each module that uses it has its own, stopped before the next module's starts
def stack_2dof(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    """The two 2-DOF simulators with their runtimes."""
    yield from _platform(tmp_path_factory, "e2e-2dof", ("end-effector-1", "cable-arm-1"), 60.0)


@pytest.fixture(scope="package")  # gone before the fault and validation tests run
def browser() -> Iterator:
    if not Path(CHROMIUM).exists():
        pytest.fail("Chromium is missing: `apt-get install chromium` (Debian's package; .ci/run installs it)",
                    pytrace=False)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = launch(playwright)
        yield browser
        browser.close()


@pytest.fixture
def page(browser, tmp_path: Path, request: pytest.FixtureRequest):
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    yield page
    if request.node.rep_call.failed if hasattr(request.node, "rep_call") else False:
        page.screenshot(path=str(tmp_path / "failure.png"), full_page=True)
    context.close()
    assert not errors, f"uncaught errors in the page: {errors}"


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"rep_{report.when}", report)
