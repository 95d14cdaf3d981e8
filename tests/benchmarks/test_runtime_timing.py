"""Smoke test of benchmarks/runtime_timing.py: the quick run (router, device, runtime and ping-pong
processes over Zenoh) reports every figure with sane types and ranges. No timing thresholds: these
machines are noisy two-core boxes; the goals are reported by the benchmark, not checked here."""

import json
import math

import pytest

from benchmarks import runtime_timing

pytestmark = pytest.mark.timeout(180)


def _number(value, low=0.0, high=math.inf):
    assert isinstance(value, (int, float)) and not isinstance(value, bool), value
    assert math.isfinite(value) and low <= value <= high, value
    return value


def test_quick_run_reports_every_figure():
    report = json.loads(json.dumps(runtime_timing.run(seconds=2.0)))  # JSON-ready
    ping = report["ping_pong_round_trip_ms"]
    assert 0 < _number(ping["p50_ms"]) <= _number(ping["p99_ms"]) <= _number(ping["max_ms"])
    assert ping["sent"] == 2000 and 0 <= ping["lost"] < ping["sent"]
    names = [f"{name}_{label}" for name, *_ in runtime_timing.SCENARIOS
             for label in ("alone", f"with_{runtime_timing.EXTRA_PAIRS}_more_sessions")]
    assert set(names) <= set(report)
    for name in names:
        r = report[name]
        assert r["devices"] in (1, 1 + runtime_timing.EXTRA_PAIRS)
        _number(r["on_time_ratio"], 0.0, 1.0)
        assert isinstance(r["ticks_judged"], int) and r["ticks_judged"] > 0, (name, r)
        assert 0 <= r["late_ticks"] <= r["ticks_judged"]
        assert 0 <= r["longest_late_run"] <= r["late_ticks"]
        lat = r["latency_round_trip_ms"]
        assert 0 < _number(lat["p50"]) <= _number(lat["p99"]) <= _number(lat["max"]) + 1e-9, (name, lat)
        assert r["latency_samples"] > 0
        _number(r["latency_vs_ping_pong"]["p50"])
        _number(r["latency_vs_ping_pong"]["p99"])
        for key in ("meets_on_time_goal", "meets_latency_goal_p50", "meets_latency_goal_p99",
                    "session_stopped_cleanly"):
            assert isinstance(r[key], bool)
        assert isinstance(r["session_fault"], str)
        for process in ("router", "device", "runtime"):
            _number(r["cpu_cores"][process], 0.0, 2.0 * (runtime_timing.os.cpu_count() or 1))
        for process in ("device", "runtime"):
            gc = r["gc_pauses"][process]
            assert isinstance(gc["count"], int) and gc["count"] >= 0
            assert 0 <= _number(gc["max_ms"]) <= _number(gc["total_ms"]) + 1e-9
        assert set(r["scheduling"]) == {"router", "device", "runtime"}
        if r["devices"] > 1:
            assert len(r["other_sessions"]) == runtime_timing.EXTRA_PAIRS
            for other in r["other_sessions"].values():
                _number(other["on_time_ratio"], 0.0, 1.0)
