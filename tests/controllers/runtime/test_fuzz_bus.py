"""Fuzzing the control surface with real processes: malformed control queries and commands are refused with
an error and change nothing.

A bus router, a simulated PVSED (``python -m devices.sim pvsed``) and its runtime (``python -m
controllers.runtime``) run as separate processes (``bus_rig``); this process starts a TPI session over the
bus and then, with Hypothesis, sends

1. garbage control queries to the runtime (``keys.runtime_control``): random bytes, MessagePack of the wrong
   shape, RuntimeRequest-like maps with wrong types, unknown ops, out-of-range or unknown parameters,
   NaN/inf, huge numbers, foreign session ids, invalid modes, ids with '/' and '*';
2. garbage on the device's command key (``keys.device_command``) while the session runs;
3. garbage control queries to the device (``keys.device_control``, and a few on ``keys.device_info``).

What each case must get is decided per case by decoding it here with the bus codec (the same contract the
processes use) and by the state of the session: a refusal (ok False, a code, a non-empty error) for
everything malformed or not allowed now, an ok for the few well-formed requests that are legitimately
accepted and change nothing (``status``, ``resume`` of a running session, ``set_mode`` to the current mode,
``set_params`` of the current values, the device's ``activate`` while active). Requests that are legitimate
and do act (``estop``, ``stop``, ``pause``, a real parameter change, a device ``deactivate`` …) are not
what is fuzzed here and are left out. After every case the runtime's status is unchanged (state, session,
controller, params, forced mode, no fault, device active); after each property the session still streams
telemetry, never faulted, and the device never left ``active``; the device's exit line counts exactly the
command payloads it had to drop.

Focused tests pin what the fuzzing found: payloads nested deeper than the interpreter's recursion limit (the
codec raised RecursionError instead of DecodeError: the runtime's loop faulted the session and never answered);
wildcard keys; and two holes it found on the command key, now closed: a well-formed Command with a huge seq
from another publisher (dropped when it is not the session's; applied when it copies the session's id — only
access control on the bus could stop that — and then the runtime faults the session at the next state, since
the device reports a command it never sent), and stale Commands from another publisher that displaced the
runtime's (an old seq is dropped on arrival now).

Each test has its own device and runtime (a fresh id), one pair at a time on the machine. The devices run
with a 500 ms watchdog (``WATCHDOG_PERIODS``) rather than 40 ms, so that a loaded machine does not trip it.
"""

from __future__ import annotations

import ast
import itertools
import math
import re
import threading
import time
from dataclasses import dataclass
from typing import get_args

import msgspec
import pytest
import zenoh
from hypothesis import HealthCheck, example, given, reject, settings
from hypothesis import strategies as st

from controllers.registry import REGISTRY
from controllers.runtime.bindings import binding_for
from devices.protocol import keys
from devices.protocol.codec import DecodeError, decode, encode
from devices.protocol.messages import (
    Command,
    DeviceControlReply,
    DeviceControlRequest,
    DeviceInfo,
    DeviceState,
    ForcedMode,
    InfoRequest,
    RuntimeOp,
    RuntimeRequest,
    RuntimeStatus,
    SessionEvent,
    SpoolRequest,
    TelemetryBatch,
)
from tests.controllers.runtime.bus_rig import PATIENT, Rig, RigBus

pytestmark = [pytest.mark.bus, pytest.mark.timeout(120)]

SESSION = "fuzz-session-1"
BAD_EVENTS = {"faulted", "stopped", "safety_stop", "watchdog", "estop", "device_lost", "paused"}
FUZZ = settings(max_examples=200, deadline=None, database=None, derandomize=False,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                       HealthCheck.data_too_large])

# --- building blocks ----------------------------------------------------------------------------------

INT64 = st.integers(min_value=-(2**63), max_value=2**64 - 1)  # what MessagePack can carry
HUGE = st.sampled_from([2**63 - 1, 2**63, 2**64 - 1, -(2**63), 1e308, -1e308, 5e-324, math.nan, math.inf, -math.inf,
                        -0.0, 10**18])
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), INT64, HUGE)
SCALARS = st.one_of(st.none(), st.booleans(), NUMBERS, st.text(max_size=12), st.binary(max_size=12))
ANY = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                    st.dictionaries(st.text(max_size=6), inner, max_size=4),
                                                    st.dictionaries(st.integers(-5, 5), inner, max_size=2)),
                   max_leaves=10)
BAD_IDS = st.sampled_from(["a/b", "*", "**", "$*", "fuzz-session-1/*", "fuzz-session-1/..", "?x", "#", "", " ",
                           "x" * 65, "é", "rehab/v1/session/x/telemetry", SESSION + "\x00", SESSION.upper()])
TAGS = ["runtime_request", "runtime_reply", "command", "device_control", "device_control_reply", "device_state",
        "info_request", "spool_request", "telemetry_batch", "session_event", "RuntimeRequest", ""]


def run_fuzz(test, examples: list[dict]) -> None:
    """Run a ``@given`` test with explicit ``examples`` (keyword dicts) first, under the FUZZ settings."""
    for kwargs in reversed(examples):
        test = example(**kwargs)(test)
    FUZZ(test)()


def tally(counts: dict, outcome: str) -> None:
    counts[outcome] = counts.get(outcome, 0) + 1


def with_unknown_fields(maps: st.SearchStrategy[dict]) -> st.SearchStrategy[dict]:
    """``maps`` with, sometimes, fields the message does not have."""
    extra = st.dictionaries(st.text(min_size=1, max_size=8), ANY, max_size=2)
    return st.tuples(maps, extra).map(lambda pair: {**pair[1], **pair[0]})


def packed(values: st.SearchStrategy) -> st.SearchStrategy[bytes]:
    return values.map(msgspec.msgpack.encode)


def mutated(valid: bytes) -> st.SearchStrategy[bytes]:
    """A valid encoding truncated, with a byte changed, or with junk appended."""
    return st.one_of(
        st.integers(0, len(valid) - 1).map(lambda n: valid[:n]),
        st.tuples(st.integers(0, len(valid) - 1), st.integers(0, 255)).map(
            lambda p: valid[:p[0]] + bytes([p[1]]) + valid[p[0] + 1:]),
        st.binary(min_size=1, max_size=16).map(lambda junk: valid + junk),
    )


def deep(prefix: bytes, depth: int = 100_000) -> bytes:
    """``prefix`` (a map header and keys) followed by ``depth`` nested one-element arrays."""
    return prefix + b"\x91" * depth + b"\xc0"


def nested_map(tag: str, field: str, extra: dict | None = None, inner: str | None = None) -> bytes:
    """A map of ``tag`` whose ``field`` (last; with ``inner``: the map ``{inner: …}`` there) holds arrays nested
    far beyond any sane depth."""
    head = {"type": tag, **(extra or {})}
    header = bytes([0x80 | (len(head) + 1)])
    body = b"".join(msgspec.msgpack.encode(k) + msgspec.msgpack.encode(v) for k, v in head.items())
    prefix = header + body + msgspec.msgpack.encode(field)
    if inner is not None:
        prefix += b"\x81" + msgspec.msgpack.encode(inner)
    return deep(prefix)


@dataclass(frozen=True)
class Snapshot:
    """What a garbage request must not change."""

    state: str
    session_id: str
    controller: str
    params: dict
    forced_mode: str
    fault: str
    device_status: str
    device_online: bool

    @classmethod
    def of(cls, status: RuntimeStatus) -> Snapshot:
        return cls(status.state, status.session_id, status.controller, dict(status.params), status.forced_mode,
                   status.fault, status.device_status, status.device_online)


# --- fixtures -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bus(tmp_path_factory):
    bus = RigBus(tmp_path_factory.mktemp("fuzz-bus"))
    try:
        yield bus
    finally:
        bus.close()


_rigs = itertools.count(1)
# 500 ms instead of 40: what is tested here is what garbage does, not how a starved process keeps its 500 Hz
# deadline; on a loaded two-core machine (other test runs) a runtime can miss 40 ms, even 200 ms, now and then
WATCHDOG_PERIODS = 250


def running_rig(bus: RigBus, name: str) -> Rig:
    """A fresh device and runtime (a new id each time: its own logs, no stale liveliness) with a session."""
    rig = Rig(bus, f"{name}-{next(_rigs)}", "pvsed", "--patient", "moderate",
              "--watchdog-periods", str(WATCHDOG_PERIODS))
    try:
        rig.wait_ready()
        rig.start_session(SESSION)
        rig.wait_streaming(5)
        with rig.watch.lock:  # from here on the device must report nothing but active
            rig.watch.statuses.clear()
    except BaseException:
        rig.close()
        raise
    return rig


@pytest.fixture
def rig(bus):
    """A TPI session running on a PVSED. One per test: the processes of one rig at a time on the machine (two
    devices and two runtimes at once starve each other on two cores), and a test that finds a bug leaves no
    faulted session to the next."""
    rig = running_rig(bus, "pvsed-fuzz")
    try:
        yield rig
    finally:
        rig.close()


def assert_session_healthy(rig: Rig, before: Snapshot, seq_before: int) -> None:
    """The session still streams (batch seq advances, in order), never faulted or paused, the device never
    left ``active``, and the status is what it was."""
    newest = rig.wait_streaming(5)
    assert newest > seq_before
    status = rig.status()
    assert Snapshot.of(status) == before, f"{status}\n{rig.logs()}"
    assert status.telemetry_seq > seq_before
    with rig.watch.lock:
        batches = list(rig.watch.batches)
        events = [(e.kind, e.message) for e in rig.watch.events]
        statuses = set(rig.watch.statuses)
        undecodable = rig.watch.undecodable
    assert all(b > a for a, b in zip(batches, batches[1:])), "telemetry batches repeated or out of order"
    assert not [e for e in events if e[0] in BAD_EVENTS], events
    assert statuses == {"active"}, statuses
    assert undecodable == 0
    assert rig.runtime.poll() is None and rig.device.poll() is None


# --- 1. runtime control queries -----------------------------------------------------------------------

OPS = list(get_args(RuntimeOp))
MODES = list(get_args(ForcedMode))
TPI_PARAMS = sorted(REGISTRY["tpi"].params_schema["properties"])

session_ids = st.one_of(st.just(""), st.just(SESSION), BAD_IDS, st.text(max_size=70), NUMBERS)
param_values = st.one_of(NUMBERS, ANY, st.lists(NUMBERS, min_size=1, max_size=3))
param_maps = st.dictionaries(st.one_of(st.sampled_from(TPI_PARAMS), st.text(max_size=10)), param_values, max_size=4)
runtime_request_maps = with_unknown_fields(st.fixed_dictionaries(
    {"type": st.one_of(st.just("runtime_request"), st.just("runtime_request"), st.sampled_from(TAGS),
                       st.text(max_size=8))},
    optional={
        "protocol_version": st.one_of(st.just(1), st.just(1), NUMBERS, st.text(max_size=3)),
        "op": st.one_of(st.sampled_from(OPS), st.sampled_from(OPS), st.text(max_size=12), NUMBERS, st.none()),
        "session_id": session_ids,
        "controller": st.one_of(st.sampled_from(["tpi", "stiffness_mapping", "", "TPI"]), st.text(max_size=12),
                                NUMBERS),
        "params": st.one_of(param_maps, param_maps, ANY),
        "patient": st.one_of(st.just(PATIENT), st.dictionaries(st.text(max_size=10), param_values, max_size=3), ANY),
        "mode": st.one_of(st.none(), st.sampled_from(MODES), st.sampled_from(MODES), st.text(max_size=18), NUMBERS),
        "reason": st.one_of(st.text(max_size=30), NUMBERS, st.none()),
        "supervision": st.one_of(st.sampled_from(["local", "remote"]), st.text(max_size=8), NUMBERS),
        "duration_s": NUMBERS,
    },
))
# well-formed requests (they decode), with values the runtime has to judge: foreign or odd session ids, every
# op, unknown or out-of-range parameters, NaN, huge numbers, every mode
well_formed_requests = st.builds(
    lambda **fields: encode(RuntimeRequest(**fields)),
    op=st.sampled_from(OPS),
    session_id=st.one_of(st.just(""), st.just(SESSION), st.just(SESSION), BAD_IDS, st.text(max_size=70)),
    controller=st.sampled_from(["tpi", "", "stiffness_mapping", "nope"]),
    params=param_maps,
    patient=st.one_of(st.just(PATIENT), st.dictionaries(st.text(max_size=10), param_values, max_size=3)),
    mode=st.one_of(st.none(), st.sampled_from(MODES)),
    reason=st.text(max_size=20),
)
VALID_STATUS = encode(RuntimeRequest(op="status"))
VALID_SET_PARAMS = encode(RuntimeRequest(op="set_params", session_id=SESSION, params={"R_a": 1e9}))
runtime_payloads = st.one_of(
    well_formed_requests,
    well_formed_requests,
    well_formed_requests,
    st.binary(max_size=200),
    packed(ANY),
    packed(runtime_request_maps),
    packed(runtime_request_maps),
    packed(runtime_request_maps),
    mutated(VALID_STATUS),
    mutated(VALID_SET_PARAMS),
)


@dataclass(frozen=True)
class Expect:
    ok: bool | None  # None: an op this test does not know (one being added): only the invariants hold
    code: str = ""


def expected_runtime_reply(payload: bytes, current: Snapshot, info: DeviceInfo) -> Expect:
    """What the runtime must answer while ``current`` runs; ``reject()`` for a legitimate request that acts."""
    try:
        request = decode(keys.runtime_control("x"), payload)  # the key is the same for any id
    except DecodeError:
        return Expect(False, "bad_request")
    if not isinstance(request, RuntimeRequest):  # e.g. a RuntimeReply sent as a query
        return Expect(False, "bad_request")
    op = request.op
    if op == "status":
        return Expect(True)
    if op in ("start", "reset"):
        return Expect(False, "busy")
    if op == "estop":
        reject()  # an E-stop from anyone is obeyed (whatever its session id): legitimate, and it acts
    if op in ("pause", "resume", "stop", "set_mode", "set_params"):
        if request.session_id and request.session_id != current.session_id:
            return Expect(False, "wrong_session")
        if op in ("pause", "stop"):
            reject()
        if op == "resume":
            return Expect(True)  # the session runs: nothing to resume
        if op == "set_mode":
            if request.mode is None:
                return Expect(False, "bad_request")
            if request.mode == current.forced_mode:
                return Expect(True)
            reject()
        merged = {**current.params, **request.params}
        try:
            binding_for("tpi", info).make_params(merged, info, PATIENT)
        except Exception:  # noqa: BLE001 - whatever the law refuses, the runtime must refuse (not crash on)
            return Expect(False, "invalid_params")
        if merged == current.params:
            return Expect(True)
        reject()
    return Expect(None)


RUNTIME_EXAMPLES = [
    b"",
    b"\xc1",  # never used in MessagePack
    msgspec.msgpack.encode({"type": "runtime_request", "op": "set_params", "session_id": SESSION,
                            "params": {"R_a": math.nan}}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "set_params", "session_id": SESSION,
                            "params": {"k_max": 1e308, "R_a": -math.inf}}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "set_params", "session_id": SESSION,
                            "params": {"R_a": 2**64 - 1}}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "set_params", "params": {"no_such": 1}}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "set_mode", "mode": "turbo"}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "set_mode", "session_id": SESSION}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "stop", "session_id": "*"}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "pause", "session_id": "fuzz-session-1/*"}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "start", "session_id": "a/b",
                            "controller": "tpi", "patient": PATIENT}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "launch"}),
    msgspec.msgpack.encode({"type": "runtime_request", "op": "status", "protocol_version": 2}),
    b"\x00" * 100_000,
]


def _runtime_case(rig: Rig, before: Snapshot, payload: bytes) -> str:
    expect = expected_runtime_reply(payload, before, rig.info)
    reply = rig.runtime_query(payload)
    assert reply is not None, f"no reply to {payload[:200]!r}\n{rig.logs()}"
    if expect.ok is not None:
        assert reply.ok == expect.ok, (payload[:300], reply)
        if not expect.ok:
            assert reply.code == expect.code, (payload[:300], reply)
    if not reply.ok:
        assert reply.error and reply.code, reply
    assert Snapshot.of(reply.status) == before, (payload[:300], reply.status)
    assert Snapshot.of(rig.status()) == before, payload[:300]
    return "ok" if reply.ok else reply.code


def test_garbage_runtime_control_queries_are_refused_and_change_nothing(rig: Rig):
    before = Snapshot.of(rig.status())
    assert before.state == "running" and before.session_id == SESSION and before.device_status == "active"
    seq_before = rig.wait_streaming(1)

    seen: dict[str, int] = {}

    def case(payload: bytes) -> None:
        tally(seen, _runtime_case(rig, before, payload))

    run_fuzz(given(payload=runtime_payloads)(case), [{"payload": p} for p in RUNTIME_EXAMPLES])
    assert_session_healthy(rig, before, seq_before)
    print(f"\nruntime control fuzz: replies {seen}")


WILDCARD_KEYS = ["rehab/v1/runtime/*/control", "rehab/v1/runtime/**", "rehab/v1/*/{device}/control", "rehab/v1/**"]
WILDCARD_PAYLOADS = [b"", b"\x93\x01\x02", encode(RuntimeRequest(op="stop", session_id="*")),
                     encode(DeviceControlRequest(op="configure", config={"patient": "severe"}))]


def test_wildcard_queries_reach_the_queryables_and_are_refused(rig: Rig):
    """A get on a wildcard key reaches the runtime's (and the device's, and the spool's) queryables with the
    wildcard as the key: refused (it is not a concrete bus key), answered, nothing changed."""
    before = Snapshot.of(rig.status())
    seq_before = rig.wait_streaming(1)
    for key in (k.format(device=rig.id) for k in WILDCARD_KEYS):
        for payload in WILDCARD_PAYLOADS:
            answers = []
            for reply in rig.z.get(key, payload=payload, timeout=2.0):
                assert reply.ok is not None, reply.err.payload.to_bytes()
                answers.append(reply.ok.payload.to_bytes())
            assert answers, f"nobody answered on {key}"
            for data in answers:
                message = msgspec.msgpack.decode(data)
                if message.get("type") == "device_info":
                    continue  # the info queryable answers anything
                if message.get("type") == "spool_reply":  # the session's spool (on rehab/v1/**)
                    assert message["error"] and not message["batches"], (key, payload, message)
                    continue
                assert message["ok"] is False and message["error"], (key, payload, message)
            assert Snapshot.of(rig.status()) == before, (key, payload)
    assert_session_healthy(rig, before, seq_before)


# --- 3. device control queries ------------------------------------------------------------------------

DEVICE_OPS = ["configure", "activate", "deactivate", "reset", "estop", "protective_stop"]
CONFIG_NAMES = ["patient", "schedule", "load_kg", "patient_params", "hum_mV", "mains_hz"]
device_control_maps = with_unknown_fields(st.fixed_dictionaries(
    {"type": st.one_of(st.just("device_control"), st.just("device_control"), st.sampled_from(TAGS),
                       st.text(max_size=8))},
    optional={
        "protocol_version": st.one_of(st.just(1), st.just(1), NUMBERS),
        "op": st.one_of(st.sampled_from(DEVICE_OPS), st.sampled_from(["configure", "activate"]), st.text(max_size=12),
                        NUMBERS, st.none()),
        "reason": st.one_of(st.text(max_size=30), NUMBERS),
        "config": st.one_of(st.dictionaries(st.one_of(st.sampled_from(CONFIG_NAMES), st.text(max_size=8)), ANY,
                                            max_size=3), ANY),
        "ok": ANY, "status": ANY, "error": ANY,  # a reply's fields
    },
))
well_formed_device_requests = st.builds(
    lambda **fields: encode(DeviceControlRequest(**fields)),
    op=st.sampled_from(["configure", "activate"]),  # the others act (deactivate, reset, estop, protective_stop)
    reason=st.text(max_size=20),
    config=st.dictionaries(st.one_of(st.sampled_from(CONFIG_NAMES), st.text(max_size=8)), ANY, max_size=3),
)
VALID_CONFIGURE = encode(DeviceControlRequest(op="configure", config={"patient": "severe"}))
device_control_payloads = st.one_of(
    well_formed_device_requests,
    well_formed_device_requests,
    st.binary(max_size=200),
    packed(ANY),
    packed(device_control_maps),
    packed(device_control_maps),
    mutated(VALID_CONFIGURE),
    st.just(encode(DeviceControlReply(ok=True, op="activate", status="active"))),
)


def expected_device_reply(payload: bytes) -> bool:
    """ok expected from the device (active, in a session); ``reject()`` for a legitimate op that acts."""
    try:
        request = decode(keys.device_control("x"), payload)
    except DecodeError:
        return False
    if not isinstance(request, DeviceControlRequest):
        return False
    if request.op == "configure":
        return False  # accepted only while inactive
    if request.op == "activate":
        return True  # already active: nothing changes
    reject()  # deactivate, reset, estop, protective_stop: legitimate, and they act
    raise AssertionError("unreachable")


DEVICE_CONTROL_EXAMPLES = [
    {"payload": b"", "target": "control"},
    {"payload": b"\x00" * 100_000, "target": "control"},
    {"payload": encode(DeviceControlRequest(op="configure", config={"patient": "nobody", "load_kg": math.nan})),
     "target": "control"},
    {"payload": msgspec.msgpack.encode({"type": "device_control", "op": "self_destruct"}), "target": "control"},
    {"payload": b"garbage", "target": "info"},
]


def _device_control_case(rig: Rig, before: Snapshot, payload: bytes, target: str) -> str:
    if target == "info":
        answer = rig.query(keys.device_info(rig.id), payload)
        assert isinstance(answer, DeviceInfo) and answer.device_id == rig.id, answer
    else:
        expect = expected_device_reply(payload)
        answer = rig.query(keys.device_control(rig.id), payload)
        assert isinstance(answer, DeviceControlReply), (payload[:200], answer, rig.logs())
        assert answer.ok == expect, (payload[:300], answer)
        if not answer.ok:
            assert answer.error, answer
        assert answer.status == "active", (payload[:300], answer)
    assert Snapshot.of(rig.status()) == before
    return "info" if target == "info" else "ok" if answer.ok else "refused"


def test_garbage_device_control_queries_are_refused_and_change_nothing(rig: Rig):
    before = Snapshot.of(rig.status())
    assert before.state == "running"
    seq_before = rig.wait_streaming(1)
    info_before = rig.query(keys.device_info(rig.id), encode(InfoRequest()))

    seen: dict[str, int] = {}

    def case(payload: bytes, target: str) -> None:
        tally(seen, _device_control_case(rig, before, payload, target))

    targets = st.sampled_from(["control", "control", "control", "info"])
    run_fuzz(given(payload=device_control_payloads, target=targets)(case), DEVICE_CONTROL_EXAMPLES)
    assert rig.query(keys.device_info(rig.id), encode(InfoRequest())) == info_before  # no configure went through
    assert_session_healthy(rig, before, seq_before)
    print(f"\ndevice control fuzz: replies {seen}")


# --- 2. device commands -------------------------------------------------------------------------------

STALE_MAX = 100  # well-formed commands the fuzz sends carry a seq the runtime's own passed long ago
floats_any = st.floats(allow_nan=True, allow_infinity=True)
setpoints = st.one_of(st.lists(floats_any, max_size=3), st.lists(st.floats(-1e9, -1e-9), min_size=1, max_size=2),
                      st.lists(st.floats(0, 100), min_size=1, max_size=2), ANY)
def command_maps(device_id: str) -> st.SearchStrategy[dict]:
    """Command-like maps, mostly for ``device_id``."""
    return with_unknown_fields(st.fixed_dictionaries(
        {"type": st.one_of(st.just("command"), st.just("command"), st.sampled_from(TAGS), st.text(max_size=8))},
        optional={
            "protocol_version": st.one_of(st.just(1), st.just(1), NUMBERS),
            "device_id": st.one_of(st.just(device_id), st.just(device_id), st.just(device_id + "x"), BAD_IDS,
                                   st.text(max_size=10), NUMBERS),
            "seq": st.one_of(st.integers(-3, STALE_MAX), INT64, HUGE, st.text(max_size=3)),
            "state_seq": st.one_of(st.integers(-3, 1000), INT64, HUGE, st.none()),
            "motor_torque": setpoints,
            "stiffness": setpoints,
            "position": setpoints,
            "protective_stop": st.one_of(st.just(False), st.integers(0, 1), st.text(max_size=3), st.none()),
            "session_id": st.one_of(st.just(SESSION), BAD_IDS, NUMBERS),
        },
    ))


def other_messages(device_id: str) -> st.SearchStrategy[bytes]:
    """Well-formed messages of other keys sent on the command key."""
    return st.sampled_from([
        encode(DeviceState(device_id=device_id, seq=1, t=0.0, status="active", q=[0.5], qd=[0.0])),
        encode(RuntimeRequest(op="stop", session_id=SESSION)),
        encode(DeviceControlRequest(op="deactivate")),
        encode(SpoolRequest(session_id=SESSION)),
        encode(TelemetryBatch(session_id=SESSION, seq=0, t=[0.0], series={"q_0": [0.0]})),
        encode(SessionEvent(session_id=SESSION, seq=0, t=0.0, wall_time=0.0, kind="info", message="hi")),
    ])


def command_fate(payload: bytes, device_id: str, dof: int) -> str:
    """How the device must take a payload on its command key: ``drop:<reason>`` as its DropCounter counts it,
    or ``stale`` (well-formed, for this device, but a seq long passed: counted, never applied)."""
    try:
        command = decode(keys.device_command(device_id), payload)
    except DecodeError as exc:
        return f"drop:{exc.reason}"
    assert isinstance(command, Command)
    if command.device_id != device_id:
        return "drop:wrong_device"
    if any(values and len(values) != dof for values in (command.motor_torque, command.stiffness, command.position)):
        return "drop:wrong_dof"
    if not command.protective_stop and command.session_id != SESSION:
        return "drop:wrong_session"  # the device takes the commands of the session it was activated for
    if command.protective_stop or command.seq > STALE_MAX:
        reject()  # a stop request is obeyed from anyone; a fresh seq is test_an_impostor_command_with_a_huge_seq_...
    return "stale"


def test_garbage_device_commands_are_dropped_counted_and_change_nothing(bus):
    rig = running_rig(bus, "pvsed-fuzz-cmd")  # its own: the device is stopped at the end for its counters
    try:
        dof = rig.info.dof
        before = Snapshot.of(rig.status())
        deadline = time.monotonic() + 10
        while rig.watch.state.last_command_seq <= 5 * STALE_MAX and time.monotonic() < deadline:
            time.sleep(0.05)
        assert rig.watch.state.last_command_seq > 5 * STALE_MAX, "the runtime's commands are not yet past STALE_MAX"
        seq_before = rig.wait_streaming(1)
        publisher = rig.z.declare_publisher(keys.device_command(rig.id),
                                            congestion_control=zenoh.CongestionControl.BLOCK)  # none lost
        sent: dict[str, int] = {}

        @FUZZ
        @example(payload=b"")
        @example(payload=deep(b"\x81\xa1x"))
        @example(payload=encode(Command(device_id=rig.id, seq=3, state_seq=0, motor_torque=[1.0, 2.0])))
        @example(payload=encode(Command(device_id="pvsed-other", seq=2**63, state_seq=0, motor_torque=[10.0])))
        @example(payload=msgspec.msgpack.encode({"type": "command", "device_id": rig.id, "seq": 2**64 - 1,
                                                 "state_seq": 0, "motor_torque": [math.nan]}))
        @example(payload=msgspec.msgpack.encode({"type": "command", "device_id": rig.id, "seq": 2**63, "state_seq": 0,
                                                 "stiffness": [-1.0]}))
        @example(payload=msgspec.msgpack.encode({"type": "command", "device_id": rig.id, "seq": 10**18, "state_seq": 0,
                                                 "position": [math.inf]}))
        @example(payload=encode(Command(device_id=rig.id, seq=-1, state_seq=-1, motor_torque=[5.0])))
        @given(payload=st.one_of(st.binary(max_size=200), packed(ANY), packed(command_maps(rig.id)),
                                 packed(command_maps(rig.id)), packed(command_maps(rig.id)), other_messages(rig.id),
                                 mutated(encode(Command(device_id=rig.id, seq=1, state_seq=1, motor_torque=[0.5],
                                                        stiffness=[30.0])))))
        def fuzz(payload: bytes) -> None:
            fate = command_fate(payload, rig.id, dof)
            publisher.put(payload)
            sent[fate] = sent.get(fate, 0) + 1
            with rig.watch.lock:
                state = rig.watch.state
            assert state.status == "active", (payload[:300], state, rig.logs())

        try:
            fuzz()
        finally:
            publisher.undeclare()
        time.sleep(0.3)  # the last payloads reach the device and a few more states pass
        assert rig.watch.state.status == "active"
        assert_session_healthy(rig, before, seq_before)
        log = rig.stop_device()
    finally:
        rig.close()
    final = next((line for line in log.splitlines() if " stopped: " in line), "")
    match = re.search(r"stale=(\d+) .*dropped=(\d+) (\{.*\})", final)
    assert match, log[-2000:]
    stale, dropped, reasons = int(match[1]), int(match[2]), ast.literal_eval(match[3])
    expected = {fate.split(":", 1)[1]: n for fate, n in sent.items() if fate.startswith("drop:")}
    assert dropped == sum(expected.values()) and reasons == expected, (final, sent)
    # a stale command is counted on arrival; the runtime's own commands are never stale
    assert stale == sent.get("stale", 0), (final, sent)
    print(f"\ncommand fuzz: sent {sent}; device: {final.split('commands ', 1)[-1]}")


def test_an_impostor_command_is_dropped_or_stops_the_session_at_once(rig: Rig):
    """A Command with a seq far above the runtime's from another publisher: dropped when it is not the
    session's (the session runs on); when it copies the session's id the device applies it (only access
    control on the bus could stop that), and the runtime faults the session at the next state, saying why —
    before its own commands, now stale, could trip the watchdog."""
    before = Snapshot.of(rig.status())
    seq_before = rig.wait_streaming(1)
    publisher = rig.z.declare_publisher(keys.device_command(rig.id))

    def flood(session_id: str) -> None:
        command = encode(Command(device_id=rig.id, seq=2**62, state_seq=rig.watch.state.seq, motor_torque=[0.0],
                                 stiffness=list(rig.info.stiffness_min), session_id=session_id))
        end = time.monotonic() + 50 / rig.info.rate_hz  # one alone may be superseded before the device's tick
        while time.monotonic() < end and rig.watch.state.last_command_seq < 2**62:
            publisher.put(command)
            time.sleep(0.0002)

    try:
        flood("someone-else")
        time.sleep(0.3)
        assert rig.watch.state.last_command_seq < 2**62
        assert_session_healthy(rig, before, seq_before)
        flood(SESSION)
    finally:
        publisher.undeclare()
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and rig.status().state != "faulted":
        time.sleep(0.02)
    status = rig.status()
    assert status.state == "faulted" and "never sent" in status.fault, status
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline and rig.watch.state.status != "protective_stop":
        time.sleep(0.01)
    with rig.watch.lock:
        assert rig.watch.state.status == "protective_stop", rig.watch.state
        kinds = [e.kind for e in rig.watch.events]
    assert "safety_stop" in kinds and "watchdog" not in kinds, kinds


def test_stale_commands_from_another_publisher_do_not_displace_the_runtimes(rig: Rig):
    """While the runtime commands, the share of device states reporting a missed period (no new command since
    the last tick) is the same with stale commands from another publisher arriving as without them."""
    before = Snapshot.of(rig.status())
    seq_before = rig.wait_streaming(1)
    counts = {"states": 0, "missed": 0, "worst": 0}
    lock = threading.Lock()

    def on_state(sample: zenoh.Sample) -> None:
        state = decode(keys.device_state(rig.id), sample.payload.to_bytes())
        if state.status == "active":
            with lock:
                counts["states"] += 1
                counts["missed"] += state.missed_periods > 0
                counts["worst"] = max(counts["worst"], state.missed_periods)

    def phase(seconds: float, publish) -> tuple[float, int]:
        with lock:
            counts.update(states=0, missed=0, worst=0)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            publish()
            time.sleep(0.001)  # about one per control period (2 ms)
        with lock:
            return counts["missed"] / max(1, counts["states"]), counts["worst"]

    subscriber = rig.z.declare_subscriber(keys.device_state(rig.id), on_state)
    publisher = rig.z.declare_publisher(keys.device_command(rig.id), congestion_control=zenoh.CongestionControl.BLOCK)
    stale = encode(Command(device_id=rig.id, seq=0, state_seq=0, motor_torque=[0.0],
                           stiffness=list(rig.info.stiffness_min), session_id=SESSION))  # the session's own id
    try:
        quiet, quiet_worst = phase(1.0, lambda: None)
        flooded, flooded_worst = phase(1.5, lambda: publisher.put(stale))
    finally:
        publisher.undeclare()
        subscriber.undeclare()
    status = rig.status()
    # measured before the fix: 1-3 % without, 82-97 % with
    assert flooded <= quiet + 0.25, (
        f"states with a missed period: {quiet:.0%} without, {flooded:.0%} with stale commands from another "
        f"publisher (worst run {quiet_worst} vs {flooded_worst} periods; a default device trips at 20); "
        f"session {status.state} {status.fault}")
    assert_session_healthy(rig, before, seq_before)


# --- codec: nesting ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("key, payload", [
    (keys.runtime_control("x"), nested_map("runtime_request", "params", {"op": "status"}, inner="R_a")),
    (keys.runtime_control("x"), nested_map("runtime_request", "unknown_field", {"op": "status"})),
    (keys.device_command("x"), nested_map("command", "unknown_field", {"device_id": "x"})),
    (keys.device_control("x"), nested_map("device_control", "config", {"op": "activate"}, inner="patient")),
    (keys.session_spool("x"), nested_map("spool_request", "unknown_field")),
    (keys.device_state("x"), nested_map("device_state", "unknown_field")),
], ids=["runtime-params", "runtime-unknown", "command", "device-config", "spool", "state"])
def test_deeply_nested_payloads_are_a_decode_error_not_a_recursion_error(key: str, payload: bytes):
    with pytest.raises(DecodeError) as caught:
        decode(key, payload)
    assert caught.value.reason == "malformed"


def test_a_deeply_nested_control_query_is_refused_and_changes_nothing(rig: Rig):
    """The runtime's loop and the device's query callback must answer it, not raise out of the decoder."""
    before = Snapshot.of(rig.status())
    seq_before = rig.wait_streaming(1)
    reply = rig.runtime_query(nested_map("runtime_request", "params", {"op": "status"}, inner="R_a"))
    assert reply is not None and not reply.ok and reply.code == "bad_request", f"{reply}\n{rig.logs()}"
    answer = rig.query(keys.device_control(rig.id),
                       nested_map("device_control", "config", {"op": "activate"}, inner="patient"))
    assert isinstance(answer, DeviceControlReply) and not answer.ok and answer.status == "active", answer
    assert_session_healthy(rig, before, seq_before)
