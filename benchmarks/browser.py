"""Debian's headless Chromium, as the browser tests and the dashboard benchmarks drive it (LIBRARIES.md)."""

from __future__ import annotations

import shutil
from pathlib import Path

from benchmarks.stack import ROOT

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
