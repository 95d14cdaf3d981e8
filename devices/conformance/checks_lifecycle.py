"""Checks 4, 6, 8 and the last one: lifecycle, E-stop, the command's protective-stop flag, clean exit.

Device-clock latencies are the ``t`` of the first state reporting the new status minus the ``t`` of a
reference state (the state a command answered, or the newest state when a request was sent), in s.
"""

from __future__ import annotations

import statistics
import time

from devices.conformance import steps
from devices.conformance.checks_streams import needs_info
from devices.conformance.context import Context
from devices.conformance.result import CheckResult, Findings


def check_lifecycle(ctx: Context) -> CheckResult:
    """inactive ignores commands; activate → active and commands (echoing state_seq) are applied, in
    order; deactivate → inactive and commands are ignored again."""
    missing = needs_info(ctx, "lifecycle")
    if missing:
        return missing
    f = Findings("lifecycle")
    p = ctx.probe
    state = steps.go_inactive(ctx, f)
    if state is None:
        return f.result("")
    mark = p.mark()
    steps.send_commands(ctx, 5)
    steps.not_applied(ctx, f, mark, state.last_command_seq, "commands sent while inactive")

    sent_from = len(p.sent)
    start = steps.go_active(ctx, f, warmup_periods=ctx.periods(ctx.config.follow_s))
    if start is None:
        return f.result("")
    mark = p.mark()
    if steps.control(ctx, f, "deactivate", ok=True, status="inactive") is not None:
        steps.await_status(ctx, f, "inactive", mark, "after deactivate")
    p.respond(False)
    sent = p.sent[sent_from:]
    active = [s for _, s in p.states_since(start) if s.status == "active"]
    shown = [s.last_command_seq for s in active]
    sent_seqs = {c.seq for c in sent}
    applied = set(shown) & sent_seqs
    # -1: no command applied yet in this activation (a state sent before the first command arrived)
    unknown = sorted(set(shown) - sent_seqs - {state.last_command_seq, -1})
    backwards = sum(b < a for a, b in zip(shown, shown[1:]))
    # periods from the state a command answered to the first state that shows it applied
    first_shown: dict[int, int] = {}
    for s in active:
        first_shown.setdefault(s.last_command_seq, s.seq)
    lags = [first_shown[c.seq] - c.state_seq for c in sent if c.seq in first_shown]
    f.measure(commands_sent=len(sent), commands_applied=len(applied), active_states=len(active),
              apply_lag_periods_p50=float(statistics.median(lags)) if lags else None,
              apply_lag_periods_max=max(lags) if lags else None,
              missed_periods_max=max((s.missed_periods for s in active[5:]), default=None))
    f.expect(len(sent) > 0, "the device never reported active, so no command was sent")
    f.expect(not unknown, f"last_command_seq showed seqs never sent: {unknown[:5]}")
    f.expect(backwards == 0, f"last_command_seq went backwards {backwards} times")
    f.expect(len(applied) >= 0.5 * len(sent),
             f"only {len(applied)} of {len(sent)} commands answered every active state showed as applied")
    mark = p.mark()
    latest = p.latest()
    steps.send_commands(ctx, 3)
    steps.not_applied(ctx, f, mark, latest.last_command_seq, "commands sent after deactivate")
    return f.result(f"{len(applied)}/{len(sent)} commands applied while active, lag p50 "
                    f"{f.measured['apply_lag_periods_p50']} periods; none while inactive")


def check_estop(ctx: Context) -> CheckResult:
    """From active, the estop op → estop at once (within the states already in flight), latched until
    reset (commands not applied, activate refused, deactivate does not clear it), reset → inactive."""
    missing = needs_info(ctx, "estop")
    if missing:
        return missing
    f = Findings("estop")
    p = ctx.probe
    if steps.restart_active(ctx, f) is None:
        return f.result("")
    before = p.latest()
    mark = p.mark()
    sent_wall = time.perf_counter()
    reply = steps.control(ctx, f, "estop", ok=True, status="estop")
    reply_wall = time.perf_counter()
    p.respond(False)
    found = steps.await_status(ctx, f, "estop", mark, "after estop")
    if reply is None or found is None:
        steps.go_inactive(ctx, f)
        return f.result("")
    index, wall, stop = found
    # States published before the device took the request may still arrive after its reply. Which were
    # published after it is told by the device clock: the reply came at device time t_reply at the latest.
    t_reply = p.device_time_at(reply_wall)
    after_reply = [s for w, s in p.states_since(mark) if w > reply_wall and s.seq < stop.seq]
    late = [s for s in after_reply if t_reply is not None and s.t > t_reply + ctx.period
            + ctx.config.transport_allowance_s]
    f.measure(reply_ms=(reply_wall - sent_wall) * 1e3, latency_device_ms=(stop.t - before.t) * 1e3,
              latency_wall_ms=(wall - sent_wall) * 1e3, states_after_reply_before_estop=len(after_reply),
              reason=stop.reason)
    f.expect(not late, f"{len(late)} states published more than a period + "
                       f"{ctx.config.transport_allowance_s * 1e3:g} ms after the estop reply still said "
                       f"{late[0].status if late else ''!r}")
    f.expect(bool(stop.reason), "the estop state gives no reason")
    steps.latched(ctx, f, "estop")
    return f.result(f"estop shown {f.measured['latency_wall_ms']:.1f} ms after the request "
                    f"({len(after_reply)} states in flight), latched until reset")


def check_stop_flag(ctx: Context) -> CheckResult:
    """A command with ``protective_stop`` stops the device at once (≤ 1 period + transport allowance after
    the state it answers, device clock) and latches it; so does one with a stale seq."""
    missing = needs_info(ctx, "stop_flag")
    if missing:
        return missing
    f = Findings("stop_flag")
    p = ctx.probe
    bound = ctx.period + ctx.config.transport_allowance_s
    start = steps.restart_active(ctx, f)
    if start is None:
        return f.result("")
    p.respond_finally(lambda seq, state_seq: p.command(seq, state_seq, protective_stop=True))
    sent = p.wait_final(ctx.config.status_timeout_s)
    if f.expect(sent is not None, "no active state to answer with the stop request"):
        found = steps.await_status(ctx, f, "protective_stop", start, "after the stop request")
        answered = steps.answered_state(ctx, start, sent.state_seq)
        if found and answered:
            latency = found[2].t - answered.t
            f.measure(latency_device_ms=latency * 1e3, latency_wall_ms=(found[1] - sent.wall) * 1e3,
                      reason=found[2].reason)
            if not f.expect(latency <= bound + 1e-9, f"protective stop {latency * 1e3:.1f} ms after the state "
                                                     f"the request answered (limit {bound * 1e3:.1f} ms)"):
                f.measure(inconclusive="timing bound exceeded; repeated once to rule out a late bus")
            f.expect(bool(found[2].reason), "the protective stop gives no reason")
        steps.latched(ctx, f, "protective_stop")
    p.respond(False)

    # a stop request is obeyed whatever its seq (a runtime's out-of-band stop may reuse an old one)
    if steps.restart_active(ctx, f) is not None:
        first = min((c.seq for c in p.sent[-10:]), default=1)
        p.respond(False)
        mark = p.mark()
        latest = p.latest()
        wall = p.send(p.command(first - 1, latest.seq, protective_stop=True))
        found = p.wait_status("protective_stop", ctx.config.status_timeout_s, mark)
        if f.expect(found is not None, "a stop request with a stale seq was ignored"):
            latency = found[2].t - latest.t
            f.measure(stale_latency_device_ms=latency * 1e3, stale_latency_wall_ms=(found[1] - wall) * 1e3)
            if not f.expect(latency <= bound + 1e-9, f"a stop request with a stale seq took {latency * 1e3:.1f}"
                                                     f" ms (limit {bound * 1e3:.1f} ms): ignored until the watchdog?"):
                f.measure(inconclusive="timing bound exceeded; repeated once to rule out a late bus")
    p.respond(False)
    steps.go_inactive(ctx, f)
    return f.result(f"stopped {f.measured.get('latency_device_ms', float('nan')):.1f} ms after the answered "
                    f"state (device clock), {f.measured.get('latency_wall_ms', float('nan')):.1f} ms wall; "
                    "stale-seq request obeyed too")


def check_stop_flag_superseded(ctx: Context) -> CheckResult:
    """A stop request followed within the same control period by an ordinary command still stops the
    device (a stop request latches on arrival; it does not have to be the newest command)."""
    missing = needs_info(ctx, "stop_flag_superseded")
    if missing:
        return missing
    f = Findings("stop_flag_superseded")
    p = ctx.probe
    bound = ctx.period + ctx.config.transport_allowance_s
    if steps.restart_active(ctx, f) is None:
        return f.result("")
    p.respond(False)
    mark = p.mark()
    latest = p.latest()
    stop_seq = p.take_seq()
    wall = p.send(p.command(stop_seq, latest.seq, protective_stop=True))
    p.send(p.command(p.take_seq(), latest.seq))  # e.g. the next control tick's output, a moment later
    p.respond(True)  # the runtime keeps commanding: only the stop request can end the active status
    found = p.wait_status("protective_stop", bound + 0.2, mark)  # still active by then: the request is lost
    p.respond(False)
    if f.expect(found is not None, "a stop request followed at once by an ordinary command was lost: the device "
                                   "applied the later command and stayed active"):
        latency = found[2].t - latest.t
        f.measure(latency_device_ms=latency * 1e3, latency_wall_ms=(found[1] - wall) * 1e3)
        f.expect(latency <= bound + 1e-9, f"stopped only {latency * 1e3:.1f} ms later (limit {bound * 1e3:.1f} ms)")
    steps.go_inactive(ctx, f)
    return f.result("a superseded stop request still stopped the device")


def check_final(ctx: Context) -> CheckResult:
    """The suite leaves the device reset and inactive, still streaming."""
    f = Findings("final_state")
    state = steps.go_inactive(ctx, f)
    if state is not None:
        f.measure(last_seq=state.seq, reason=state.reason)
    return f.result("device reset and inactive")
