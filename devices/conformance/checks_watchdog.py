"""Check 5: the watchdog. Commands every active state for ``command_s``, then silence: the device must
report protective_stop within ``watchdog_periods`` control periods + the transport allowance of the state
the last command answered (device clock), not before ``watchdog_periods`` periods after it applied that
command, with a reason, latched until ``reset``.
"""

from __future__ import annotations

from devices.conformance import steps
from devices.conformance.checks_streams import needs_info
from devices.conformance.context import Context
from devices.conformance.result import CheckResult, Findings


def check_watchdog(ctx: Context) -> CheckResult:
    missing = needs_info(ctx, "watchdog")
    if missing:
        return missing
    f = Findings("watchdog")
    p = ctx.probe
    period = ctx.period
    periods = ctx.info.watchdog_periods
    bound = periods * period + ctx.config.transport_allowance_s
    if steps.go_inactive(ctx, f) is None:
        return f.result("")
    sent_from = len(p.sent)
    start = steps.go_active(ctx, f, warmup_periods=ctx.periods(ctx.config.command_s))
    if start is None:
        return f.result("")
    last = p.respond(False)
    found = p.wait_status("protective_stop", periods * period + ctx.config.status_timeout_s + 1.0, start)
    sent = p.sent[sent_from:]
    f.measure(commands_sent=len(sent), command_s=(sent[-1].wall - sent[0].wall) if sent else 0.0)
    if not f.expect(found is not None, f"no protective_stop within {periods} periods + "
                                       f"{ctx.config.status_timeout_s + 1.0:g} s of silence"):
        steps.go_inactive(ctx, f)
        return f.result("")
    _, stop_wall, stop = found
    states = [s for _, s in p.states_since(start)]
    applied = next((s for s in states if last is not None and s.last_command_seq == last.seq), None)
    commanding = [s for s in states if s.seq <= (applied.seq if applied else stop.seq - periods)]
    f.measure(missed_periods_max_while_commanding=max((s.missed_periods for s in commanding), default=None),
              reason=stop.reason, stop_missed_periods=stop.missed_periods, stop_last_command_seq=stop.last_command_seq,
              last_command_sent=last.seq if last else None)
    if last is None or stop_wall < last.wall:
        f.fail(f"protective stop while commands still flowed ({stop.reason!r}; max missed periods "
               f"{f.measured['missed_periods_max_while_commanding']}): commands too late for the device?")
        steps.latched(ctx, f, "protective_stop")
        return f.result("")
    answered = steps.answered_state(ctx, start, last.state_seq)
    if f.expect(answered is not None, f"the state {last.state_seq} the last command answered was not seen"):
        latency = stop.t - answered.t
        f.measure(latency_device_ms=latency * 1e3, limit_ms=bound * 1e3)
        if not f.expect(latency <= bound + 1e-9, f"protective stop {latency * 1e3:.1f} ms after the state the "
                                                 f"last command answered (limit {periods} periods + "
                                                 f"{ctx.config.transport_allowance_s * 1e3:g} ms = "
                                                 f"{bound * 1e3:.1f} ms)"):
            f.measure(inconclusive="timing bound exceeded; repeated once to rule out a late bus")
    if f.expect(applied is not None, f"no state showed the last command {last.seq} applied"):
        since_applied = stop.t - applied.t
        f.measure(since_applied_device_ms=since_applied * 1e3)
        f.expect(since_applied >= (periods - 0.5) * period,
                 f"tripped {since_applied * 1e3:.1f} ms after the last command was applied, before "
                 f"{periods} periods ({periods * period * 1e3:.1f} ms)")
    f.measure(latency_wall_ms=(stop_wall - last.wall) * 1e3)
    f.expect(bool(stop.reason), "the watchdog stop gives no reason")
    f.expect(stop.missed_periods >= periods,
             f"the stop state reports missed_periods {stop.missed_periods}, fewer than the {periods} that tripped it")
    f.expect(stop.last_command_seq == last.seq,
             f"the stop state reports last_command_seq {stop.last_command_seq}, the last command was {last.seq}")
    steps.latched(ctx, f, "protective_stop")
    return f.result(f"protective stop {f.measured.get('latency_device_ms', float('nan')):.1f} ms after the "
                    f"answered state on the device clock (limit {bound * 1e3:.1f} ms), "
                    f"{f.measured['latency_wall_ms']:.1f} ms wall after the last command; latched until reset")
