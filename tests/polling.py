"""Waiting in tests for something another process does (a recording to grow, a page to show a value)."""

from __future__ import annotations

import time


def wait_for(predicate, timeout: float, what: str):
    """The first true value of ``predicate()``, polled every 0.1 s; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
