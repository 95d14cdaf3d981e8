"""Smoke test of benchmarks/closed_loop.py: a very short run has the report's shape and sane numbers.
No timing thresholds: machines are noisy, the goal is reported by the benchmark, not checked here."""

import json
import math

from benchmarks import closed_loop


def test_short_run_reports_realtime_factors_baselines_and_where_the_time_goes():
    report = json.loads(json.dumps(closed_loop.run(seconds=0.2, profile_s=0.1)))  # JSON-ready
    assert set(report) == {f"{c}_on_{d}_{r:g}hz" for c, d, r in closed_loop.CASES}
    for name, case in report.items():
        for key in ("realtime_factor", "realtime_factor_through_codec", "realtime_factor_simulator_alone",
                    "realtime_factor_plain_numpy"):
            assert math.isfinite(case[key]) and case[key] > 0, (name, key, case[key])
        assert case["fault"] == "none"
        if "_on_pvsed_" in name:  # the same loop with its science replaced by constants ran to its end
            assert math.isfinite(case["realtime_factor_plumbing_alone"]) and case["realtime_factor_plumbing_alone"] > 0
        assert isinstance(case["meets_goal"], bool)
        where = case["where_the_time_goes"]
        assert 99.0 <= sum(where["share_pct"].values()) <= 101.0
        assert {"control_law", "node_and_bus_codec", "simulator_and_patient"} <= set(where["share_pct"])
        assert 0 < len(where["top_own_time_pct"]) <= 8
