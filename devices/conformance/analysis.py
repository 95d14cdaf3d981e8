"""Pure judgements over what a device answered and published (no bus, no clock): reusable in unit tests.

Times: ``wall`` is the receiving side's ``time.perf_counter()`` (s); ``t`` / ``t0`` are the device clock (s).
The rate of a stream is judged on the device's own clock (its ``t`` against its ``seq``), because the
receiving side of a loaded 2-core machine sees scheduling noise; wall-clock gaps are measured and reported
separately, and only a device clock that runs away from wall time fails.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from devices.protocol.messages import DeviceInfo, DeviceState, EmgBlock, ReferenceState
from devices.conformance.result import CheckResult, Findings

STATUSES = ("inactive", "active", "protective_stop", "estop")
LATCHED = ("protective_stop", "estop")

RATE_TOLERANCE = 0.01  # relative: device-clock rate vs info.rate_hz
CLOCK_RATIO_RANGE = (0.85, 1.15)  # device seconds per wall second over the window
WALL_GAP_PERIODS = 3  # a wall-clock interval between two states longer than this many periods is a gap
# Missing seqs tolerated per stream: publications use congestion control DROP (a slow link never stalls the
# device clock), so when a sender's or the router's transmit thread is starved for ~15 ms on a loaded 2-core
# machine, samples are lost on the way (up to ~8 % seen with every core busy). Such losses keep t = seq /
# rate_hz; a device that skips seqs itself breaks that (the device-clock check) unless it skips whole
# periods. A gap spanning a watchdog time fails: a runtime would have had nothing to answer for that long.
MAX_LOST_FRACTION = 0.10


def _finite(values: Sequence[float]) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def info_problems(info: DeviceInfo, device_id: str) -> list[str]:
    """Everything internally inconsistent in a DeviceInfo (empty when it is consistent)."""
    p: list[str] = []
    dof = info.dof
    if info.device_id != device_id:
        p.append(f"info names device {info.device_id!r}, asked {device_id!r}")
    if not info.kind:
        p.append("kind is empty")
    if dof < 1:
        p.append(f"dof {dof} < 1")
    for name in ("joint_names", "joint_min", "joint_max", "velocity_max", "torque_max"):
        if len(getattr(info, name)) != dof:
            p.append(f"{name} has {len(getattr(info, name))} entries for {dof} DOF")
    if len(set(info.joint_names)) != len(info.joint_names) or not all(info.joint_names):
        p.append(f"joint names are not unique and non-empty: {info.joint_names}")
    for name in ("joint_min", "joint_max", "velocity_max", "torque_max", "stiffness_min", "stiffness_max"):
        if not _finite(getattr(info, name)):
            p.append(f"{name} holds a non-finite value")
    for i, (lo, hi) in enumerate(zip(info.joint_min, info.joint_max)):
        if not lo < hi:
            p.append(f"joint {i}: joint_min {lo} is not below joint_max {hi}")
    if any(v <= 0 for v in info.velocity_max):
        p.append(f"velocity_max must be positive: {info.velocity_max}")
    if any(v < 0 for v in info.torque_max):
        p.append(f"torque_max must not be negative: {info.torque_max}")
    if bool(info.stiffness_min) != bool(info.stiffness_max):
        p.append("stiffness_min and stiffness_max must be both given or both empty")
    elif info.stiffness_min:
        if len(info.stiffness_min) != dof or len(info.stiffness_max) != dof:
            p.append(f"stiffness limits have {len(info.stiffness_min)}/{len(info.stiffness_max)} entries for {dof} DOF")
        for i, (lo, hi) in enumerate(zip(info.stiffness_min, info.stiffness_max)):
            if not 0 <= lo <= hi:
                p.append(f"joint {i}: stiffness range [{lo}, {hi}] is not 0 ≤ min ≤ max")
    if not (math.isfinite(info.rate_hz) and info.rate_hz > 0):
        p.append(f"rate_hz {info.rate_hz} is not positive")
    if not (math.isfinite(info.physics_rate_hz) and info.physics_rate_hz > 0):
        p.append(f"physics_rate_hz {info.physics_rate_hz} is not positive")
    elif info.rate_hz > 0:
        ratio = info.physics_rate_hz / info.rate_hz
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            p.append(f"physics rate {info.physics_rate_hz} Hz is not an integer multiple of the control rate "
                     f"{info.rate_hz} Hz")
    if info.watchdog_periods < 1:
        p.append(f"watchdog_periods {info.watchdog_periods} < 1")
    if bool(info.emg_channels) != (info.emg_rate_hz > 0):
        p.append(f"emg channels {info.emg_channels} and emg_rate_hz {info.emg_rate_hz} disagree "
                 "(channels need a positive rate and a rate needs channels)")
    if len(set(info.emg_channels)) != len(info.emg_channels) or not all(info.emg_channels):
        p.append(f"emg channel names are not unique and non-empty: {info.emg_channels}")
    if not math.isfinite(info.emg_rate_hz):
        p.append("emg_rate_hz is not finite")
    return p


def seq_defects(seqs: Sequence[int]) -> dict[str, int]:
    """Counts over consecutive seqs: gaps (jumps > 1), missing (seqs skipped), the longest run of missing
    seqs, duplicates and backwards steps."""
    gaps = missing = longest = duplicates = backwards = 0
    for a, b in zip(seqs, seqs[1:]):
        step = b - a
        if step > 1:
            gaps += 1
            missing += step - 1
            longest = max(longest, step - 1)
        elif step == 0:
            duplicates += 1
        elif step < 0:
            backwards += 1
    return {"gaps": gaps, "missing": missing, "longest_gap": longest, "duplicates": duplicates,
            "backwards": backwards}


def seq_problem(stream: str, defects: dict[str, int], expected: int, longest_allowed: int,
                max_lost_fraction: float = MAX_LOST_FRACTION) -> str | None:
    """Duplicates and steps back always fail; missing seqs fail beyond ``max_lost_fraction`` of
    ``expected`` or in a run longer than ``longest_allowed``."""
    if (defects["duplicates"] or defects["backwards"] or defects["missing"] > max_lost_fraction * expected
            or defects["longest_gap"] > longest_allowed):
        return (f"{stream} seq not increasing by exactly one: {defects['gaps']} gaps ({defects['missing']} "
                f"missing of {expected}, longest {defects['longest_gap']}), {defects['duplicates']} duplicates, "
                f"{defects['backwards']} steps back" + (" — two devices publishing under one id?"
                                                         if defects["backwards"] > 1 else ""))
    return None


def _lost_note(defects: dict[str, int], what: str) -> str:
    return f"{defects['missing']} {what} lost in transit" if defects["missing"] else "no seq gaps"


def analyze_states(samples: Sequence[tuple[float, DeviceState]], info: DeviceInfo, min_window_s: float = 2.0,
                   joint_limit_tol: float = 0.0, name: str = "state_stream") -> CheckResult:
    """Rate, seq, device clock, lengths, limits and status of a recorded DeviceState stream.

    ``joint_limit_tol`` (rad) is how far a joint angle may read beyond [joint_min, joint_max] (compliant
    end stops, sensor noise); the largest excursion is reported either way. |qd| ≤ velocity_max strictly.
    """
    f = Findings(name)
    period = 1.0 / info.rate_hz
    n = len(samples)
    f.measure(states=n)
    if n < 2:
        f.fail(f"only {n} states received")
        return f.result("")
    walls = [w for w, _ in samples]
    states = [s for _, s in samples]
    seqs = [s.seq for s in states]
    ts = [s.t for s in states]

    defects = seq_defects(seqs)
    f.measure(seq_first=seqs[0], seq_last=seqs[-1], **{f"seq_{k}": v for k, v in defects.items()})
    problem = seq_problem("state", defects, seqs[-1] - seqs[0] + 1, info.watchdog_periods - 1)
    if problem:
        f.fail(problem)

    t_steps = [b - a for a, b in zip(ts, ts[1:])]
    not_increasing = sum(step <= 0 for step in t_steps)
    f.expect(not_increasing == 0, f"device clock t not strictly increasing at {not_increasing} states")

    window_device = ts[-1] - ts[0]
    window_wall = walls[-1] - walls[0]
    f.measure(window_device_s=window_device, window_wall_s=window_wall)
    f.expect(window_device >= min_window_s - 2 * period,
             f"stream window {window_device:.2f} s on the device clock is shorter than {min_window_s:g} s")
    if seqs[-1] != seqs[0] and window_device > 0:
        rate = (seqs[-1] - seqs[0]) / window_device
        f.measure(rate_device_hz=rate)
        f.expect(abs(rate / info.rate_hz - 1) <= RATE_TOLERANCE,
                 f"rate on the device clock {rate:.2f} Hz, info says {info.rate_hz:g} Hz")
    residual = max(abs((t - ts[0]) - (s - seqs[0]) * period) for t, s in zip(ts, seqs))
    f.measure(t_vs_seq_residual_ms=residual * 1e3)
    f.expect(residual <= 0.5 * period,
             f"device clock t strays {residual * 1e3:.2f} ms from seq / rate_hz (limit half a period)")
    if window_wall > 0:
        ratio = window_device / window_wall
        f.measure(rate_wall_hz=(n - 1) / window_wall, device_per_wall_s=ratio)
        f.expect(CLOCK_RATIO_RANGE[0] <= ratio <= CLOCK_RATIO_RANGE[1],
                 f"device clock ran {ratio:.3f} s per wall second (allowed {CLOCK_RATIO_RANGE[0]}–"
                 f"{CLOCK_RATIO_RANGE[1]})")
    wall_steps = [b - a for a, b in zip(walls, walls[1:])]
    gaps = [step for step in wall_steps if step > WALL_GAP_PERIODS * period]
    f.measure(wall_gaps=len(gaps), wall_gap_max_ms=max(wall_steps) * 1e3)

    bad_len = [s.seq for s in states if len(s.q) != info.dof or len(s.qd) != info.dof]
    f.expect(not bad_len, f"{len(bad_len)} states with q/qd not of {info.dof} values (first seq {bad_len[:1]})")
    for field in ("motor_q", "motor_qd", "stiffness", "stiffness_actuator"):
        odd = [s.seq for s in states if len(getattr(s, field)) not in (0, info.dof)]
        f.expect(not odd, f"{len(odd)} states with {field} neither empty nor of {info.dof} values")
    q_out = qd_out = beyond = 0
    excursion = 0.0  # rad, the farthest a joint angle read beyond its limits
    q_lo = [math.inf] * info.dof
    q_hi = [-math.inf] * info.dof
    qd_abs = [0.0] * info.dof
    for s in states:
        for i, (q, qd) in enumerate(zip(s.q[: info.dof], s.qd[: info.dof])):
            q_lo[i], q_hi[i], qd_abs[i] = min(q_lo[i], q), max(q_hi[i], q), max(qd_abs[i], abs(qd))
            out = max(info.joint_min[i] - q, q - info.joint_max[i], 0.0)
            if out > 0:
                beyond += 1
                excursion = max(excursion, out)
            if out > joint_limit_tol:
                q_out += 1
            if abs(qd) > info.velocity_max[i]:
                qd_out += 1
    f.measure(q_min=q_lo, q_max=q_hi, qd_abs_max=qd_abs, q_beyond_limits=beyond, q_beyond_limits_max_rad=excursion)
    f.expect(q_out == 0, f"{q_out} joint angles more than {joint_limit_tol:.4f} rad outside [joint_min, joint_max]"
                         f" (seen {q_lo}…{q_hi} rad)")
    f.expect(qd_out == 0, f"{qd_out} joint velocities beyond velocity_max (seen up to {qd_abs} rad/s)")

    statuses = sorted({s.status for s in states})
    f.measure(statuses=statuses)
    f.expect(all(s in STATUSES for s in statuses), f"unknown status values {statuses}")
    silent = [s.seq for s in states if s.status in LATCHED and not s.reason]
    f.expect(not silent, f"{len(silent)} stopped states without a reason")
    odd = [s.seq for s in states if s.last_command_seq < -1 or s.missed_periods < 0]
    f.expect(not odd, f"{len(odd)} states with last_command_seq < -1 or negative missed_periods")
    note = f"; {beyond} angles up to {math.degrees(excursion):.2f}° beyond the limits (tolerated)" if beyond else ""
    return f.result(f"{n} states, {f.measured.get('rate_device_hz', 0):.1f} Hz on the device clock "
                    f"({f.measured.get('rate_wall_hz', 0):.1f} Hz received), {_lost_note(defects, 'states')}, "
                    f"{len(gaps)} wall gaps > {WALL_GAP_PERIODS} periods (max {max(wall_steps) * 1e3:.1f} ms)"
                    + note)


def analyze_reference(refs: Sequence[tuple[float, ReferenceState]],
                      samples: Sequence[tuple[float, DeviceState]], info: DeviceInfo,
                      name: str = "reference_stream") -> CheckResult:
    """ReferenceState is optional; when published it must come at the device rate with each state's seq
    and t, and hold ``dof`` angles (rad) and velocities (rad/s). A device whose info lists its ``streams``
    must publish the reference exactly when it lists it."""
    f = Findings(name)
    f.measure(references=len(refs), states=len(samples))
    declared = "reference" in info.streams if info.streams else None
    if not refs:
        f.expect(not declared, "the info lists a reference stream, but none was published")
        return f.result("no reference stream published (optional)" if declared is None
                        else "no reference stream, as the info says")
    f.expect(declared is not False, "references published, but the info's streams do not list them")
    period = 1.0 / info.rate_hz
    items = [r for _, r in refs]
    defects = seq_defects([r.seq for r in items])
    f.measure(**{f"seq_{k}": v for k, v in defects.items()})
    problem = seq_problem("reference", defects, items[-1].seq - items[0].seq + 1, info.watchdog_periods - 1)
    if problem:
        f.fail(problem)
    state_t = {s.seq: s.t for _, s in samples}
    matched = [(r, state_t[r.seq]) for r in items if r.seq in state_t]
    f.measure(matched_states=len(matched))
    f.expect(len(matched) >= 0.9 * len(items), f"only {len(matched)} of {len(items)} references share a "
                                               "state's seq")
    skew = max((abs(r.t - t) for r, t in matched), default=0.0)
    f.measure(t_vs_state_max_ms=skew * 1e3)
    f.expect(skew <= 0.5 * period, f"reference t differs from its state's t by up to {skew * 1e3:.2f} ms")
    bad = [r.seq for r in items if len(r.q) != info.dof]
    f.expect(not bad, f"{len(bad)} references without {info.dof} values")
    if samples:
        f.expect(abs(len(items) - len(samples)) <= 0.02 * len(samples) + 2,
                 f"{len(items)} references for {len(samples)} states: not at the device rate")
    return f.result(f"{len(items)} references, seq and t equal to the states', {_lost_note(defects, 'references')}")


def analyze_emg(blocks: Sequence[tuple[float, EmgBlock]], samples: Sequence[tuple[float, DeviceState]],
                info: DeviceInfo, name: str = "emg_stream") -> CheckResult:
    """EmgBlock: seq contiguous, t0 advancing by the sample count / rate, channels and rate as the info
    says, finite samples (mV), and keeping pace with the device clock of the states."""
    f = Findings(name)
    f.measure(blocks=len(blocks))
    if not info.emg_channels:
        f.expect(not blocks, f"{len(blocks)} EMG blocks published but the info lists no EMG channels")
        return f.result("no EMG channels in the info and none published")
    if not info.emg_rate_hz > 0:
        f.fail(f"the info lists EMG channels {info.emg_channels} at {info.emg_rate_hz} Hz")
        return f.result("")
    if len(blocks) < 2:
        f.fail(f"the info lists EMG channels {info.emg_channels} but only {len(blocks)} blocks arrived")
        return f.result("")
    items = [b for _, b in blocks]
    defects = seq_defects([b.seq for b in items])
    f.measure(**{f"seq_{k}": v for k, v in defects.items()})
    sizes = [len(b.samples[0]) if b.samples else 0 for b in items]
    block_s = max(sizes) / info.emg_rate_hz
    longest = int(info.watchdog_periods / info.rate_hz / block_s) if block_s > 0 else 0
    problem = seq_problem("emg", defects, items[-1].seq - items[0].seq + 1, longest)
    if problem:
        f.fail(problem)
    wrong_channels = [b.seq for b in items if list(b.channels) != list(info.emg_channels)]
    f.expect(not wrong_channels, f"{len(wrong_channels)} blocks with channels other than {info.emg_channels}")
    wrong_rate = sorted({b.rate_hz for b in items if b.rate_hz != info.emg_rate_hz})
    f.expect(not wrong_rate, f"blocks at {wrong_rate} Hz, info says {info.emg_rate_hz:g} Hz")
    f.measure(block_samples=sorted(set(sizes)))
    f.expect(min(sizes) > 0, "empty EMG blocks")
    non_finite = sum(not _finite(row) for b in items for row in b.samples)
    f.expect(non_finite == 0, f"{non_finite} EMG rows hold non-finite samples")
    sample_period = 1.0 / info.emg_rate_hz
    # t0 advances by the samples in between, also across a lost block (blocks of equal size)
    jumps = [abs(b.t0 - (a.t0 + n * (b.seq - a.seq) * sample_period)) for a, b, n in zip(items, items[1:], sizes)
             if b.seq > a.seq]
    worst = max(jumps, default=0.0)
    f.measure(t0_step_error_ms=worst * 1e3)
    f.expect(worst <= 0.5 * sample_period, f"t0 does not advance by the sample count / rate (off by up to "
                                           f"{worst * 1e3:.3f} ms)")
    if samples:
        emg_span = items[-1].t0 + sizes[-1] * sample_period - items[0].t0
        state_span = samples[-1][1].t - samples[0][1].t
        slack = 2 * max(sizes) * sample_period + 2 / info.rate_hz
        f.measure(emg_span_s=emg_span, state_span_s=state_span)
        f.expect(abs(emg_span - state_span) <= slack,
                 f"EMG covered {emg_span:.3f} s of device time while the states covered {state_span:.3f} s")
    return f.result(f"{len(items)} blocks of {sorted(set(sizes))} samples at {info.emg_rate_hz:g} Hz, "
                    f"channels {list(info.emg_channels)}, t0 contiguous, {_lost_note(defects, 'blocks')}")
