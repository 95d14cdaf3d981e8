"""First paint of every dashboard page, cold and warm cache, measured (benchmarks/first_paint.py) and written as
``first-paint.json``. Timings on a shared two-core machine are noisy: the goal (≤ 1 s) is the benchmark's; this
asserts that each page paints and shows its heading."""

from __future__ import annotations

import json

import pytest

from benchmarks import first_paint
from benchmarks.stack import Stack

pytestmark = pytest.mark.e2e


def test_every_page_paints_and_shows_its_heading(stack: Stack, browser, tmp_path):
    session_id = first_paint.ended_session(stack)
    result = first_paint.measure(browser, stack, first_paint.pages_of(session_id), repeats=1)
    (tmp_path / "first-paint.json").write_text(json.dumps(result, indent=2))
    print("\nfirst paint:", json.dumps(result, indent=2))
    for name in first_paint.pages_of(session_id):
        for cache in ("cold_cache", "warm_cache"):
            figures = result[name][cache]
            assert figures["first_contentful_paint"] and figures["heading_shown"], (name, cache, figures)
            assert figures["heading_shown"]["max"] > 0, (name, cache, figures)
