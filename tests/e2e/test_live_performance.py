"""The live page with a 1 kHz device: end-to-end latency, frames drawn, rAF rate and CPU, measured and reported
(benchmarks/live_dashboard.py measures; this writes its figures to ``live-performance.json``). Timings on a
shared two-core machine are noisy (inside the full suite a run has drawn 7 fps where it draws 30 alone): the
goals are measured by the benchmark, and this asserts only that the stream reaches the page and the charts redraw."""

from __future__ import annotations

import json
import os

import pytest

from benchmarks import live_dashboard as bench
from benchmarks.stack import Stack
from tests.e2e.helpers import sign_in

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]


def test_the_live_page_keeps_up_with_a_1khz_device(stack: Stack, page, tmp_path):
    with bench.fast_device(stack.zenoh_endpoint, tmp_path / "fast") as procs:
        bench.wait_online(stack, bench.FAST_DEVICE, procs)
        sign_in(stack, page, without_3d_view=True)
        session_id = bench.start_session(stack, bench.FAST_DEVICE)
        try:
            result = bench.measure_session_page(page, stack.url, session_id, seconds=3.0)
            page.screenshot(path=str(tmp_path / "live-1khz.png"), full_page=True)
        finally:
            bench.stop_session(stack, session_id)
    result["load_avg_at_end"] = [round(v, 2) for v in os.getloadavg()]
    (tmp_path / "live-performance.json").write_text(json.dumps(result, indent=2))
    print("\nlive page, 1 kHz device:", json.dumps(result, indent=2))

    # shown next to the connection state: "· 42 ms"
    assert result["shown"].startswith("·") and result["shown"].endswith("ms"), result["shown"]
    for phase in ("window_10s", "window_20s"):
        figures = result[phase]
        assert figures["samples_per_s"] > 500, figures  # the 1 kHz stream reaches the page
        assert figures["latency_ms"]["batches"] > 50, figures
        # a page that stops drawing or falls seconds behind fails; the goals (100 ms, 30 fps) are benchmarked
        assert figures["latency_ms"]["p95"] < 2000, figures
        assert figures["charts_fps"] > 2, figures
