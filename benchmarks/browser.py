"""Debian's headless Chromium, as the browser tests and the dashboard benchmarks drive it (LIBRARIES.md)."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from benchmarks.stack import ROOT, Stack, start_stack

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1200, "height": 850}


def launch(playwright):
    """A headless Chromium browser (Playwright's ``Browser``)."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)


def unavailable() -> str | None:
    """Why a benchmark in the browser cannot run here, or None."""
    if not Path(CHROMIUM).exists():
        return f"no Chromium at {CHROMIUM}"
    if not (ROOT / "frontend" / "dist" / "index.html").exists():
        return "the dashboard is not built (make frontend)"
    return None


@contextmanager
def platform_and_browser() -> Iterator[tuple[Stack, object, Path]]:
    """The launcher's whole platform on free ports (its devices ready) and a headless Chromium, both stopped on
    exit: (stack, Playwright ``Browser``, a scratch folder removed with them). Check ``unavailable()`` first."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        stack = start_stack(Path(tmp) / "stack")
        try:
            stack.wait_devices_ready()
            with sync_playwright() as playwright:
                browser = launch(playwright)
                try:
                    yield stack, browser, Path(tmp)
                finally:
                    browser.close()
        finally:
            stack.stop()
