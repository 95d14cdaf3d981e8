"""``python -m benchmarks [--quick]``: run every benchmark, print a table, write benchmarks/results/*.json."""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import (
    closed_loop,
    controller_ticks,
    first_paint,
    live_dashboard,
    recorder_load,
    recording,
    review,
    runtime_timing,
    session_list,
    simulators,
)
from benchmarks.clinic import drop_database, postgres_database


def _print_table(result: dict, indent: int) -> None:
    for key, value in result.items():
        if isinstance(value, dict):
            print(" " * indent + key)
            _print_table(value, indent + 2)
        else:
            print(" " * indent + f"{key:{34 - indent}s} {value}")


def _recording(quick: bool) -> dict:
    minutes = 3.0 if quick else 30.0
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        print(f"recording {minutes:g} min at 500 Hz on SQLite…", flush=True)
        results["sqlite"] = recording.run(f"sqlite:///{tmp}/bench.db", minutes)
    pg = postgres_database()
    if pg is None:
        results["postgres"] = {"skipped": "PostgreSQL did not answer"}
        return results
    try:
        print(f"recording {minutes:g} min at 500 Hz on PostgreSQL…", flush=True)
        results["postgres"] = recording.run(pg, minutes)
    finally:
        drop_database(pg)
    return results


def _simulators_lockstep(quick: bool) -> dict:
    print("simulators in lockstep (real-time factor per kind)…", flush=True)
    return simulators.lockstep(seconds=5.0 if quick else 20.0)


def _simulators_paced(quick: bool) -> dict:
    paced_s = 10.0 if quick else 60.0
    print(f"simulators paced in real time: the PVSED alone, then all at once ({paced_s:g} s each)…", flush=True)
    return simulators.paced(seconds=paced_s)


def _closed_loop(quick: bool) -> dict:
    print("closed loop (controllers.simulate: each law on its simulator in lockstep)…", flush=True)
    return closed_loop.run(seconds=10.0 if quick else 60.0)


def _controller_ticks(quick: bool) -> dict:
    ticks_s = 2.0 if quick else 60.0
    print(f"controller ticks (each law + its sEMG conditioning, {ticks_s:g} s of 500 Hz control per gc mode)…",
          flush=True)
    return controller_ticks.run(seconds=ticks_s, warmup_s=0.5 if quick else 2.0)


def _runtime_timing(quick: bool) -> dict:
    session_s = 2.0 if quick else 60.0
    print(f"runtime timing over the bus (device, runtime and router processes; {session_s:g} s per scenario)…",
          flush=True)
    return runtime_timing.run(seconds=session_s)


def _recorder_load(quick: bool) -> dict:
    if quick:
        return recorder_load.run(sessions=(1, 10), seconds=4.0, flat_out_sessions=10, flat_out_s=2.0)
    return recorder_load.run(sessions=recorder_load.SESSIONS, seconds=20.0, flat_out_s=15.0)


def _review(quick: bool) -> dict:
    if quick:
        return review.run(minutes=1.0, repeats=2, export_s=1.5)
    return review.run(minutes=30.0, repeats=3, export_s=10.0)


def _session_list(quick: bool) -> dict:
    if quick:
        return session_list.run(sessions=session_list.SESSIONS, seconds=2.0, warmup_s=0.5, one_client_s=1.0)
    return session_list.run(sessions=session_list.SESSIONS, seconds=15.0)


def _live_dashboard(quick: bool) -> dict:
    seconds = 3.0 if quick else 10.0
    print(f"live dashboard in headless Chromium with a 1 kHz device (latency, frame rate, CPU; {seconds:g} s with "
          f"10 s and with 20 s of data in the window)…", flush=True)
    return live_dashboard.run(seconds=seconds)


def _first_paint(quick: bool) -> dict:
    repeats = 2 if quick else 5
    print(f"first paint of the dashboard's pages in headless Chromium ({repeats} cold and {repeats} warm loads each)…",
          flush=True)
    return first_paint.run(repeats=repeats)


SECTIONS = {"simulators_lockstep": _simulators_lockstep, "simulators_paced": _simulators_paced,
            "closed_loop": _closed_loop, "controller_ticks": _controller_ticks, "recording": _recording,
            "runtime_timing": _runtime_timing, "recorder_load": _recorder_load, "review": _review,
            "session_list": _session_list, "live_dashboard": _live_dashboard, "first_paint": _first_paint}


def interpreter() -> dict:
    """The Python the numbers were measured on: a build on a shared libpython runs the same loop with about a
    fifth more instructions than a static one (the Makefile prefers the distribution's)."""
    return {"version": platform.python_version(), "implementation": platform.python_implementation(),
            "executable": sys.executable, "base_prefix": sys.base_prefix,
            "shared_libpython": "libpython" in _linked_libraries(sys.executable)}


def _linked_libraries(executable: str) -> str:
    """What the executable links dynamically (``ldd``), "" where that cannot be read."""
    try:
        return subprocess.run(["ldd", os.path.realpath(executable)], capture_output=True, text=True,
                              timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks")
    parser.add_argument("--quick", action="store_true", help="shorter runs (a smoke test of the benchmarks)")
    parser.add_argument("--only", default="", metavar="NAMES",
                        help=f"comma-separated sections to run (default all: {', '.join(SECTIONS)})")
    args = parser.parse_args()
    names = [n.strip() for n in args.only.split(",") if n.strip()] or list(SECTIONS)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)}; choose from {', '.join(SECTIONS)}")
    report: dict = {"when": time.strftime("%Y-%m-%dT%H:%M:%S"), "machine": platform.platform(),
                    "cpus": os.cpu_count(), "interpreter": interpreter(), "results": {}}
    for name in names:
        report["results"][name] = SECTIONS[name](args.quick)

    for name, result in report["results"].items():
        print(f"\n{name}")
        _print_table(result, indent=2)
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    path = out / f"report-{time.strftime('%Y%m%d-%H%M%S')}.json"
    path.write_text(json.dumps(report, indent=2))
    print(f"\nreport: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
