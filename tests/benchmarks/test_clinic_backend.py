"""Smoke test of the clinic backend's benchmarks (benchmarks/recorder_load.py, review.py, session_list.py):
their quick mode, as ``python -m benchmarks --quick`` runs it, reports every figure with sane types and
the counts agree (nothing committed that was not published, every sample accounted for, latencies
ordered). No timing thresholds: these machines are noisy two-core boxes; the goals are reported by the
benchmarks, not checked here. Needs PostgreSQL (REHAB_SKIP_POSTGRES=1 skips)."""

import json
import math
import os

import pytest

from benchmarks.__main__ import SECTIONS

pytestmark = [pytest.mark.postgres, pytest.mark.timeout(300),
              pytest.mark.skipif(os.environ.get("REHAB_SKIP_POSTGRES") == "1",
                                 reason="REHAB_SKIP_POSTGRES=1: the PostgreSQL benchmarks are skipped")]


def _number(value, low=0.0, high=math.inf):
    assert isinstance(value, (int, float)) and not isinstance(value, bool), value
    assert math.isfinite(value) and low <= value <= high, value
    return value


def _quick(name: str) -> dict:
    report = json.loads(json.dumps(SECTIONS[name](True)))  # JSON-ready
    assert "skipped" not in json.dumps(report), f"PostgreSQL did not answer: {report}"
    return report


def _ordered(stats: dict, keys=("p50_ms", "p99_ms", "max_ms")) -> None:
    values = [_number(stats[k]) for k in keys]
    assert 0 < values[0] and values == sorted(values), stats


def _load(load: dict) -> None:
    _number(load["loadavg_1min"])
    assert load["cpus"] >= 1
    if load["cpu_pressure_avg10"] is not None:
        _number(load["cpu_pressure_avg10"], 0.0, 1.0)


def test_recorder_load_quick_mode_accounts_for_every_sample():
    report = _quick("recorder_load")
    assert report["columns"] == 34 and report["rate_hz"] == 1000.0 and report["batch_samples"] == 20
    _number(report["codec_baseline"]["cpu_ms_per_session_second"], 1e-6)
    steps = [key for key in report if key.endswith("_sessions") and key != "most_sessions_kept_up"]
    assert steps, report
    for key in steps:
        r = report[key]
        n = r["sessions"]
        assert key == f"{n}_sessions"
        published, committed = r["samples_published"], r["samples_committed"]
        assert published > 0 and published % (n * 20) == 0, r  # whole batches of every session
        assert 0 <= committed <= published and r["samples_received_by_backend"] <= published
        assert r["samples_in_database"] == committed, r  # what the recorder wrote is what the database holds
        assert r["lost_on_bus_samples"] == published - r["samples_received_by_backend"]
        assert r["chunks_in_database"] * 1000 >= committed, r  # a chunk holds at most 50 batches: 1 s
        _number(r["offered_samples_per_s"], 1e-6)
        _number(r["ingested_samples_per_s"], 0.0)
        _number(r["backlog_s"]["max_steady"], -1e-9)
        age = r["chunk_age_at_commit_s"]
        assert age["p50"] is not None and 0 <= age["p50"] <= age["p99"] <= age["max"], age
        _ordered(r["chunk_write_ms"])
        for cores in r["cpu_cores"].values():
            _number(cores, 0.0, 2.0 * (os.cpu_count() or 1))
        assert r["cpu_cores"]["recorder_thread"] <= r["cpu_cores"]["backend_process"] + 0.05
        assert isinstance(r["keeps_up"], bool) and isinstance(r["drained"], bool)
        if r["keeps_up"]:
            assert r["drained"] and r["lost_on_bus_samples"] == 0 and committed == published, r
        _load(r["machine_load"])
    flat = report["flat_out"]
    assert flat["all_written"] is True
    _number(flat["realtime_factor"], 1e-6)
    assert flat["sessions_at_real_time"] == pytest.approx(flat["sessions"] * flat["realtime_factor"], rel=0.01)
    assert report["most_sessions_kept_up"] in [0] + [report[k]["sessions"] for k in steps]


def test_review_quick_mode_reads_the_whole_session_back_on_both_databases():
    report = _quick("review")
    assert set(report) == {"postgres", "sqlite"}
    for kind, r in report.items():
        assert r["database"] == kind and r["columns"] == 34
        assert r["samples"] == r["chunks"] * 1000 == round(r["minutes"] * 60_000)
        tel = r["telemetry"]
        assert tel["decimated"] is True and tel["series"] == 34 and 2 <= tel["points"] <= 2000
        assert 0 < _number(tel["min_ms"]) <= _number(tel["p50_ms"]) <= _number(tel["max_ms"])
        _number(tel["first_ms"], 1e-6)
        assert isinstance(tel["meets_goal"], bool) and tel["goal_ms"] == 300.0
        for step in ("load_decimated_ms", "to_json_lists_ms", "without_envelopes_ms"):
            _number(tel["in_process"][step], 0.0)
        for step in ("load_from_database_ms", "decimate_ms"):
            _number(tel["in_process"]["sample_path"][step], 0.0)
        assert r["envelope_megabytes"] > 0 and tel["in_process"]["path"] in ("envelopes", "samples")
        zoom = r["telemetry_zoom"]
        start, end = zoom["window_s"]
        assert 0 < start < end < r["minutes"] * 60 and zoom["series"] == 34 and 2 <= zoom["points"] <= 2000
        assert 0 < _number(zoom["min_ms"]) <= _number(zoom["p50_ms"]) <= _number(zoom["max_ms"])
        assert isinstance(zoom["meets_goal"], bool)
        assert zoom["in_process"]["path"] in ("envelopes", "samples")
        base = r["baseline_in_memory"]
        assert base["codec_plus_decimate_ms"] == pytest.approx(
            base["codec_decode_all_ms"] + base["decimate_alone_ms"], abs=0.2)
        _number(base["envelopes_decode_and_merge_ms"], 0.0)
        export = r["export_csv"]
        assert 0 < export["rows"] <= r["samples"] and _number(export["megabytes"]) > 0
        if export["complete"]:
            assert export["rows"] == r["samples"]
        _number(export["rows_per_s"], 1e-6)
        _number(export["mb_per_s"], 1e-9)
        _number(export["csv_writer_alone"]["rows_per_s"], 1e-6)
        _load(r["machine_load"])


def test_session_list_quick_mode_reports_the_list_against_health():
    report = _quick("session_list")
    r = report["postgres"]
    assert r["total_reported"] == r["sessions"] == 2000 and r["items_per_page"] == r["page"] == 50
    for name in ("list", "health", "list_one_client", "health_one_client"):
        m = r[name]
        assert m["clients"] == (1 if name.endswith("one_client") else 50)
        assert m["requests"] > 0 and m["errors"] == 0, m
        _ordered(m)
        _number(m["requests_per_s"], 1e-6)
        assert m["postgres_connections_opened"] >= 0
        for cores in m["cpu_cores"].values():
            _number(cores, 0.0, 2.0 * (os.cpu_count() or 1))
    for q in ("p50", "p99"):
        _number(r["list_vs_health"][q], 1e-6)
    _load(r["machine_load"])
