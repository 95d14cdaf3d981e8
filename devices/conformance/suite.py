"""The ordered list of checks and the runner that gives each one a deadline.

``run_suite(ctx)`` runs every check in order and returns one :class:`CheckResult` each. A check runs in
its own thread; one still running after its deadline fails ("did not finish") and the suite goes on, so
a silent device fails clearly instead of hanging. Whatever happened, the device is left reset and
inactive (``final_state`` is always run last).
"""

from __future__ import annotations

import gc
import threading
import time
from collections.abc import Callable, Sequence

from devices.conformance.checks_bad_input import check_bad_commands, check_bad_control
from devices.conformance.checks_lifecycle import (
    check_estop,
    check_final,
    check_lifecycle,
    check_stop_flag,
    check_stop_flag_superseded,
)
from devices.conformance.checks_streams import (
    check_emg_stream,
    check_info,
    check_liveliness,
    check_reference_stream,
    check_state_stream,
)
from devices.conformance.checks_watchdog import check_watchdog
from devices.conformance.context import Context
from devices.conformance.result import CheckResult

Check = Callable[[Context], CheckResult]

CHECKS: dict[str, Check] = {
    "liveliness": check_liveliness,
    "info": check_info,
    "state_stream": check_state_stream,
    "reference_stream": check_reference_stream,
    "emg_stream": check_emg_stream,
    "lifecycle": check_lifecycle,
    "watchdog": check_watchdog,
    "estop": check_estop,
    "bad_commands": check_bad_commands,
    "bad_control": check_bad_control,
    "stop_flag": check_stop_flag,
    "stop_flag_superseded": check_stop_flag_superseded,
    "final_state": check_final,
}
# SHOULDs of the contract: their failure is reported (WARN) but fails the run only with --strict
ADVISORY: frozenset[str] = frozenset()  # checks of a SHOULD of the contract (WARN); none at present
ALWAYS = ("info", "final_state")  # the others need the info; the device is always left reset


def deadline_s(ctx: Context, name: str) -> float:
    extra = {"liveliness": ctx.config.wait_s, "info": ctx.config.wait_s, "state_stream": 2.5 * ctx.config.stream_s,
             "watchdog": ctx.config.command_s}
    return ctx.config.check_timeout_s + extra.get(name, 0.0)


def starved(ctx: Context, since: int) -> str:
    """Why a failure since state index ``since`` may be the suite's or the bus's fault, not the device's:
    the watchdog tripped (missed_periods ≥ watchdog_periods) right after an active state the responder
    answered — the commands came too late. "" when nothing like that happened."""
    if ctx.info is None:
        return ""
    states = ctx.probe.states_since(since)
    for (wall, before), (_, state) in zip(states, states[1:]):
        if (before.status == "active" and state.status == "protective_stop"
                and state.missed_periods >= ctx.info.watchdog_periods and ctx.probe.responding_at(wall)):
            return (f"the watchdog tripped at seq {state.seq} while the suite was commanding every state: the "
                    "commands arrived late (suite or bus starved)")
    return ""


def _run_once(ctx: Context, name: str, check: Check) -> CheckResult:
    box: dict[str, CheckResult] = {}

    def target() -> None:
        try:
            box["result"] = check(ctx)
        except Exception as exc:  # a bug or a device answer nobody expected: report it, go on
            box["result"] = CheckResult(name, False, f"{type(exc).__name__}: {exc}")

    thread = threading.Thread(target=target, name=f"check-{name}", daemon=True)
    thread.start()
    thread.join(deadline_s(ctx, name))
    if thread.is_alive():
        ctx.probe.respond(False)
        return CheckResult(name, False, f"did not finish within {deadline_s(ctx, name):g} s")
    return box["result"]


def run_check(ctx: Context, name: str, check: Check) -> CheckResult:
    """Run one check with its deadline; an exception or a timeout becomes a failed result. A failure the
    suite or the bus may have caused (``starved``, or a check's own ``measured["inconclusive"]``) is
    repeated once; a device at fault fails both times."""
    start = time.perf_counter()
    mark = ctx.probe.mark()
    result = _run_once(ctx, name, check)
    cause = "" if result.passed else (starved(ctx, mark) or result.measured.get("inconclusive", ""))
    if cause:
        first = result
        ctx.probe.wait_periods(25, 1.0)  # let the bus drain before the second attempt
        result = _run_once(ctx, name, check)
        result.measured["first_attempt"] = {"detail": first.detail, "cause": cause}
        if result.passed:
            result.detail += f" (second attempt; the first failed: {cause})"
    result.duration_s = time.perf_counter() - start
    result.required = name not in ADVISORY
    return result


def run_suite(ctx: Context, only: Sequence[str] | None = None,
              on_result: Callable[[CheckResult], None] | None = None) -> list[CheckResult]:
    """Run the checks named in ``only`` (default all, in order; info and final_state always)."""
    unknown = set(only or ()) - set(CHECKS)
    if unknown:
        raise ValueError(f"unknown check(s) {', '.join(sorted(unknown))}; known: {', '.join(CHECKS)}")
    selected = [n for n in CHECKS if not only or n in only or n in ALWAYS]
    results: list[CheckResult] = []
    # The responder answers from this process: a collector pause of tens of ms would starve the device
    # of commands and trip its watchdog — correctly, but then the suite would be measuring itself.
    was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        for name in selected:
            result = run_check(ctx, name, CHECKS[name])
            results.append(result)
            if on_result is not None:
                on_result(result)
    finally:
        ctx.probe.respond(False)
        if was_enabled:
            gc.enable()
    return results
