"""The suite's judgements on synthetic streams and infos (no bus): what passes, what fails and why."""

from __future__ import annotations

import math

import pytest

from devices.conformance.analysis import (
    analyze_emg,
    analyze_reference,
    analyze_states,
    info_problems,
    seq_defects,
)
from devices.conformance.result import CheckResult, conforms, report, table
from devices.protocol.messages import DeviceInfo, DeviceState, EmgBlock, ReferenceState

RATE = 500.0


def make_info(**overrides) -> DeviceInfo:
    fields = dict(device_id="dev-1", kind="mock", dof=1, joint_names=["elbow"], rate_hz=RATE, physics_rate_hz=1000.0,
                  joint_min=[0.0], joint_max=[2.0], velocity_max=[6.0], torque_max=[40.0], stiffness_min=[17.0],
                  stiffness_max=[120.0], emg_channels=["biceps", "triceps"], emg_rate_hz=1000.0)
    fields.update(overrides)
    return DeviceInfo(**fields)


def stream(n: int = 1001, skip=(), q=0.5, t_of=lambda k: k / RATE, status="inactive", seq_of=lambda k: k):
    """(wall s, state) for ticks 0..n-1, ticks in ``skip`` not received."""
    return [(k / RATE + 1e-4 * (k % 3), DeviceState(device_id="dev-1", seq=seq_of(k), t=t_of(k), status=status,
                                                     q=[q], qd=[0.0]))
            for k in range(n) if k not in skip]


def test_seq_defects_counts_gaps_missing_duplicates_and_steps_back():
    assert seq_defects([1, 2, 3]) == {"gaps": 0, "missing": 0, "longest_gap": 0, "duplicates": 0, "backwards": 0}
    assert seq_defects([1, 3, 3, 7, 6]) == {"gaps": 2, "missing": 4, "longest_gap": 3, "duplicates": 1,
                                            "backwards": 1}


def test_a_consistent_info_has_no_problems():
    assert info_problems(make_info(), "dev-1") == []


@pytest.mark.parametrize("overrides, problem", [
    (dict(device_id="other"), "info names device 'other'"),
    (dict(joint_min=[2.0], joint_max=[1.0]), "is not below joint_max"),
    (dict(physics_rate_hz=750.0), "not an integer multiple"),
    (dict(emg_rate_hz=0.0), "disagree"),
    (dict(emg_channels=[], emg_rate_hz=1000.0), "disagree"),
    (dict(stiffness_max=[]), "both given or both empty"),
    (dict(velocity_max=[0.0]), "velocity_max must be positive"),
    (dict(joint_names=[""]), "joint names are not unique"),
    (dict(torque_max=[math.inf]), "torque_max holds a non-finite value"),
])
def test_inconsistent_infos_are_named(overrides, problem):
    problems = info_problems(make_info(**overrides), "dev-1")
    assert any(problem in p for p in problems), problems


def test_a_clean_stream_passes_with_its_rates():
    result = analyze_states(stream(), make_info())
    assert result.passed, result.problems
    assert result.measured["rate_device_hz"] == pytest.approx(RATE)
    assert result.measured["rate_wall_hz"] == pytest.approx(RATE, rel=1e-3)
    assert result.measured["seq_missing"] == 0 and "no seq gaps" in result.detail


def test_a_few_states_lost_in_transit_are_tolerated_and_reported():
    result = analyze_states(stream(skip={100, 101, 500}), make_info())
    assert result.passed, result.problems
    assert "3 states lost in transit" in result.detail


def test_a_gap_as_long_as_the_watchdog_fails():
    result = analyze_states(stream(skip=set(range(300, 320))), make_info())
    assert not result.passed and "longest 20" in result.detail


def test_a_device_that_skips_seqs_breaks_its_clock_and_fails():
    result = analyze_states(stream(seq_of=lambda k: k + k // 25), make_info())  # 4 %: a loss rate tolerated
    assert not result.passed
    assert "rate on the device clock 520.00 Hz" in result.detail
    assert any("device clock t strays 80.00 ms from seq / rate_hz" in p for p in result.problems)
    many = analyze_states(stream(seq_of=lambda k: k + k // 5), make_info())  # 20 %
    assert any("state seq not increasing by exactly one" in p for p in many.problems)


def test_duplicates_and_a_clock_at_the_wrong_rate_fail():
    dup = stream(n=500)
    dup.insert(10, dup[9])
    assert "1 duplicates" in analyze_states(dup, make_info(), min_window_s=0.9).detail
    slow = analyze_states(stream(t_of=lambda k: k / 250.0), make_info(), min_window_s=1.0)
    assert not slow.passed and any("rate on the device clock 250.00 Hz" in p for p in slow.problems)
    assert any("device clock ran 2.000 s per wall second" in p for p in slow.problems)


def test_joint_limits_hold_within_the_tolerance():
    result = analyze_states(stream(q=-0.005), make_info(), joint_limit_tol=math.radians(1.0))
    assert result.passed and "beyond the limits (tolerated)" in result.detail
    assert result.measured["q_beyond_limits_max_rad"] == pytest.approx(0.005)
    result = analyze_states(stream(q=2.1), make_info(), joint_limit_tol=math.radians(1.0))
    assert not result.passed and "outside [joint_min, joint_max]" in result.detail


def test_reference_must_share_the_states_seq_and_t():
    states = stream(n=200)
    refs = [(w, ReferenceState(device_id="dev-1", seq=s.seq, t=s.t, q=[0.1], qd=[0.0])) for w, s in states]
    assert analyze_reference(refs, states, make_info()).passed
    assert analyze_reference([], states, make_info()).passed  # optional stream
    shifted = [(w, ReferenceState(device_id="dev-1", seq=r.seq, t=r.t + 0.004, q=[0.1], qd=[0.0])) for w, r in refs]
    assert "differs from its state's t" in analyze_reference(shifted, states, make_info()).detail


def test_a_declared_reference_stream_must_be_published_and_only_then():
    states = stream(n=200)
    refs = [(w, ReferenceState(device_id="dev-1", seq=s.seq, t=s.t, q=[0.1], qd=[0.0])) for w, s in states]
    with_ref = make_info(streams=["state", "reference", "emg"])
    without_ref = make_info(streams=["state", "emg"])
    assert analyze_reference(refs, states, with_ref).passed
    assert analyze_reference([], states, without_ref).passed
    missing = analyze_reference([], states, with_ref)
    assert not missing.passed and "the info lists a reference stream, but none was published" in missing.detail
    extra = analyze_reference(refs, states, without_ref)
    assert not extra.passed and "the info's streams do not list them" in extra.detail


def blocks(n: int = 50, size: int = 20, channels=("biceps", "triceps"), rate=1000.0, skip=(), t0_of=None):
    t0_of = t0_of or (lambda k: k * size / rate)
    return [(k * 0.02, EmgBlock(device_id="dev-1", seq=k, t0=t0_of(k), rate_hz=rate, channels=list(channels),
                                samples=[[0.01] * size for _ in channels]))
            for k in range(n) if k not in skip]


def test_emg_blocks_contiguous_with_the_declared_channels_and_rate():
    states = stream(n=500)
    assert analyze_emg(blocks(), states, make_info()).passed
    assert analyze_emg(blocks(skip={10}), states, make_info()).passed  # one lost block, t0 still consistent
    assert "channels other than" in analyze_emg(blocks(channels=("biceps", "x")), states, make_info()).detail
    assert "blocks at [500.0] Hz" in analyze_emg(blocks(rate=500.0), states, make_info()).detail
    late = analyze_emg(blocks(t0_of=lambda k: k * 0.021), states, make_info())
    assert not late.passed and "t0 does not advance" in late.detail
    assert "only 0 blocks arrived" in analyze_emg([], states, make_info()).detail
    assert analyze_emg([], states, make_info(emg_channels=[], emg_rate_hz=0.0)).passed


def test_advisory_failures_warn_and_do_not_fail_the_run_unless_strict():
    results = [CheckResult("a", True, "fine"), CheckResult("b", False, "soft", required=False)]
    assert conforms(results) and not conforms(results, strict=True)
    assert "WARN" in table(results) and "1 advisory failed" in table(results)
    data = report("dev-1", results, measured_nan=math.nan)
    assert data["passed"] and data["warnings"] == ["b"] and data["measured_nan"] is None


def test_two_devices_under_one_id_are_suspected():
    a, b = stream(n=400), stream(n=400, seq_of=lambda k: k + 5000, t_of=lambda k: 10.0 + k / RATE)
    mixed = [x for pair in zip(a, b) for x in pair]
    result = analyze_states(mixed, make_info(), min_window_s=0.5)
    assert not result.passed and "two devices publishing under one id?" in result.detail
