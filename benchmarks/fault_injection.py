"""``python -m benchmarks.fault_injection``: inject the system-level faults into the platform and print a table.

Each scenario runs against the whole platform as ``make run`` starts it (``benchmarks.stack``: the launcher
with its router, backend, simulators and runtimes as separate processes over Zenoh), really kills or stops a
process, and returns what it measured next to its bound. ``tests/faults`` runs the same scenarios and
asserts the bounds; this script prints them (and writes ``benchmarks/results/fault_injection.json``).

- ``kill_runtime``: SIGKILL the runtime mid-session → the device's protective stop within 20 control periods
  + 10 ms of the kill (measured on the device's state stream), the recorded data up to the kill equal to the
  runtime's spool, the restarted runtime idle and the device re-armed by a reset;
- ``kill_device``: SIGKILL the simulator mid-session → the session's fault event within 1 s;
- ``backend_outage``: the backend killed and kept down 10 s mid-session, one session supervised locally and
  one remotely → the local one runs on, the remote one pauses after the grace period; once the backend is
  back, each recording holds every telemetry sequence number exactly once (a session the device's watchdog
  stopped meanwhile, its commands lost on the bus, is reported as ``watchdog_stop`` instead);
- ``router_restart``: SIGKILL the bus router and let the launcher restart it → the device and the runtime
  notice within 1 s (their logs' timestamps), the session faults by policy (the device cannot be commanded
  without the bus: its watchdog stops it), and after the router is back the device is re-armed and a new
  session runs.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import re
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh
from sqlalchemy import create_engine, text

from benchmarks.stack import Stack, start_session, start_stack
from controllers.runtime.spool import Spool
from devices.protocol import DeviceState, RuntimeReply, RuntimeRequest, SessionEvent, decode, encode, keys
from devices.protocol.bus import open_session

DEVICES = ("pvsed-1", "pvsed-2")
OUTAGE_S = 10.0
_LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d),(\d{3})")


class ScenarioError(AssertionError):
    """A scenario could not carry out a step (not a measured bound missed: those are in its result)."""


def wait_for(predicate: Callable[[], Any], timeout: float, what: str, poll: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll)
    raise ScenarioError(f"timed out after {timeout:g} s waiting for {what}")


class BusProbe:
    """A client on the stack's bus recording, with arrival times (time.time), the events of every session
    and, while ``watch_states`` is on, the states of one device (only then: decoding 500 states a second
    in this process would load the machine the scenarios measure)."""

    def __init__(self, stack: Stack):
        self.z = open_session(mode="client", connect=stack.zenoh_endpoint)
        self.states: list[tuple[float, DeviceState]] = []
        self.events: list[tuple[float, SessionEvent]] = []
        self._lock = threading.Lock()
        self._state_sub = None
        self._handles = [self.z.declare_subscriber(keys.ALL_SESSION_EVENTS, self._on_event)]

    def watch_states(self, device_id: str | None) -> None:
        """Record ``device_id``'s states from now on (None: stop)."""
        if self._state_sub is not None:
            self._state_sub.undeclare()
            self._state_sub = None
        if device_id is not None:
            self._state_sub = self.z.declare_subscriber(keys.device_state(device_id), self._on_state)

    def _on_state(self, sample: zenoh.Sample) -> None:
        now = time.time()
        payload = sample.payload.to_bytes()
        if b"protective_stop" not in payload and b"estop" not in payload:
            return  # only stops are looked for: skip decoding the rest
        state = decode(str(sample.key_expr), payload)
        with self._lock:
            self.states.append((now, state))

    def _on_event(self, sample: zenoh.Sample) -> None:
        now = time.time()
        with self._lock:
            self.events.append((now, decode(str(sample.key_expr), sample.payload.to_bytes())))

    def first_state(self, device_id: str, since: float, status: str) -> tuple[float, DeviceState] | None:
        with self._lock:
            return next(((t, s) for t, s in self.states if t >= since and s.device_id == device_id
                         and s.status == status), None)

    def first_event(self, session_id: str, since: float, kinds: set[str]) -> tuple[float, SessionEvent] | None:
        with self._lock:
            return next(((t, e) for t, e in self.events if t >= since and e.session_id == session_id
                         and e.kind in kinds), None)

    def runtime_status(self, device_id: str):
        for reply in self.z.get(keys.runtime_control(device_id), payload=encode(RuntimeRequest(op="status")),
                                timeout=2.0):
            if reply.ok is not None:
                answer = decode(keys.runtime_control(device_id), reply.ok.payload.to_bytes())
                if isinstance(answer, RuntimeReply):
                    return answer.status
        return None

    def close(self) -> None:
        self.watch_states(None)
        for handle in self._handles:
            handle.undeclare()
        self.z.close()


def _check(measured: float, bound: float, unit: str) -> dict:
    return {"measured": round(measured, 4), "bound": round(bound, 4), "unit": unit, "ok": measured <= bound}


def _device(client, device_id: str) -> dict:
    return next(d for d in client.get("/api/v1/devices").json() if d["device_id"] == device_id)


def _ready(client, device_id: str) -> None:
    """The device online and its runtime online."""
    wait_for(lambda: (d := _device(client, device_id))["online"] and d["runtime_online"], 30, f"{device_id} online")


def _start_session(client, device_id: str, supervision: str = "remote") -> str:
    _ready(client, device_id)
    response = start_session(client, device_id, "tpi", supervision=supervision)
    if response.status_code != 201:
        raise ScenarioError(f"session on {device_id} not started: {response.status_code} {response.text}")
    session_id = str(response.json()["id"])
    wait_for(lambda: client.get(f"/api/v1/sessions/{session_id}").json()["sample_count"] > 500, 15,
             f"session {session_id} recording")
    return session_id


def _stored_seqs(stack: Stack, session_id: str) -> list[int]:
    """Every telemetry batch seq the database holds for a session, with repeats (SQLite stacks)."""
    engine = create_engine(f"sqlite:///{stack.data_dir / 'rehab.db'}")
    try:
        with engine.connect() as conn:
            rows = conn.execute(text("SELECT seq, last_seq FROM telemetry_chunks WHERE session_id = :s"),
                                {"s": int(session_id)}).all()
    finally:
        engine.dispose()
    return sorted(seq for first, last in rows for seq in range(first, last + 1))


def _spool_rows(stack: Stack, device_id: str, session_id: str) -> tuple[int, int]:
    """(batches, samples) in the runtime's spool of a session."""
    spool = Spool(stack.data_dir / "spool" / device_id, session_id)
    try:
        batches = spool.read_from(0, 1_000_000)
    finally:
        spool.close()
    return len(batches), sum(len(b.t) for b in batches)


def _log_time(line: str) -> float | None:
    match = _LOG_TIME.match(line)
    if not match:
        return None
    stamp = dt.datetime.strptime(match[1], "%Y-%m-%d %H:%M:%S")
    return time.mktime(stamp.timetuple()) + int(match[2]) / 1000.0


def _first_log_line(path: Path, since: float, pattern: str) -> float | None:
    for line in path.read_text(errors="replace").splitlines():
        t = _log_time(line)
        if t is not None and t >= since - 0.001 and re.search(pattern, line):
            return t
    return None


# --- scenarios ---------------------------------------------------------------------------------------


def kill_runtime(stack: Stack, probe: BusProbe, device_id: str = "pvsed-1") -> dict:
    with stack.client() as client:
        session_id = _start_session(client, device_id)
        info = client.get("/api/v1/devices").json()
        rate = next(d for d in info if d["device_id"] == device_id)["info"]["rate_hz"]
        probe.watch_states(device_id)
        time.sleep(0.2)
        killed_at = time.time()
        os.kill(stack.pid(f"runtime-{device_id}"), signal.SIGKILL)
        try:
            arrived, state = wait_for(lambda: probe.first_state(device_id, killed_at, "protective_stop"), 5,
                                      "the device's protective stop")
        finally:
            probe.watch_states(None)
        session = wait_for(lambda: (s := client.get(f"/api/v1/sessions/{session_id}").json())["status"]
                           == "interrupted" and s, 10, "the session to be marked interrupted")
        spool_batches, spool_samples = _spool_rows(stack, device_id, session_id)
        wait_for(lambda: _device(client, device_id)["runtime_online"], 20, "the restarted runtime")
        status = probe.runtime_status(device_id)
        # a batch spooled but not yet published at the kill comes from the restarted runtime's spool
        try:
            session = wait_for(lambda: (s := client.get(f"/api/v1/sessions/{session_id}").json())["sample_count"]
                               == spool_samples and s, 10, "the recording to equal the spool")
        except ScenarioError:
            session = client.get(f"/api/v1/sessions/{session_id}").json()
        seqs = _stored_seqs(stack, session_id)
        refused = client.post("/api/v1/sessions", json={"patient_id": session["patient_id"], "device_id": device_id,
                                                        "controller": "tpi", "params": {}})
        reset = client.post(f"/api/v1/devices/{device_id}/reset")
        again = client.post("/api/v1/sessions", json={"patient_id": session["patient_id"], "device_id": device_id,
                                                      "controller": "tpi", "params": {}})
        if again.status_code == 201:
            client.post(f"/api/v1/sessions/{again.json()['id']}/stop")
    return {
        "protective_stop_after_kill": _check(arrived - killed_at, 20 / rate + 0.010, "s"),
        "stop_reason": state.reason,
        "session_status": session["status"],
        "recorded_samples": session["sample_count"],
        "spooled_samples": spool_samples,
        "recorded_equals_spool": seqs == list(range(spool_batches)) and session["sample_count"] == spool_samples,
        "restarted_runtime_state": status.state if status else "no answer",
        "start_refused_until_reset": refused.status_code == 409 and reset.status_code == 200,
        "rearmed_session_started": again.status_code == 201,
    }


def kill_device(stack: Stack, probe: BusProbe, device_id: str = "pvsed-1") -> dict:
    with stack.client() as client:
        session_id = _start_session(client, device_id)
        killed_at = time.time()
        os.kill(stack.pid(f"sim-{device_id}"), signal.SIGKILL)
        arrived, event = wait_for(lambda: probe.first_event(session_id, killed_at, {"device_lost", "faulted"}), 5,
                                  "the session's fault event")
        session = wait_for(lambda: (s := client.get(f"/api/v1/sessions/{session_id}").json())["status"] == "faulted"
                           and s, 10, "the recorded fault")
        wait_for(lambda: _device(client, device_id)["online"], 20, "the restarted simulator")
    return {"fault_event_after_kill": _check(arrived - killed_at, 1.0, "s"),
            "event": f"{event.kind}: {event.message}", "session_status": session["status"]}


def backend_outage(stack: Stack, probe: BusProbe, seconds: float = OUTAGE_S,
                   local: str = "pvsed-1", remote: str = "pvsed-2") -> dict:
    with stack.client() as client:
        sessions = {local: _start_session(client, local, "local"), remote: _start_session(client, remote, "remote")}
    launcher = stack.process.pid
    os.kill(launcher, signal.SIGSTOP)  # the launcher would restart the backend at once
    try:
        down_at = time.time()
        os.kill(stack.pid("backend"), signal.SIGKILL)
        time.sleep(seconds)
    finally:
        os.kill(launcher, signal.SIGCONT)
    wait_for(lambda: _healthy(stack), 60, "the restarted backend")
    up_at = time.time()
    result: dict = {"outage_s": round(up_at - down_at, 2)}
    with stack.client() as client:
        for device_id, session_id in sessions.items():
            lost = probe.first_event(session_id, down_at, {"backend_lost"})
            paused = probe.first_event(session_id, down_at, {"paused"})
            expected = "running" if device_id == local else "paused"
            try:  # the backend learns of a pause during its absence from the runtime's spool, within seconds
                status = wait_for(lambda: (s := client.get(f"/api/v1/sessions/{session_id}").json())["status"]
                                  == expected and s, 10, f"the session {expected}")
            except ScenarioError:
                status = client.get(f"/api/v1/sessions/{session_id}").json()
            entry: dict = {"supervision": "local" if device_id == local else "remote",
                           "backend_lost_event": lost is not None,
                           "status_after_outage": status["status"]}
            if device_id == remote:
                entry["paused_after_loss_s"] = round(paused[0] - lost[0], 3) if paused and lost else None
                if status["status"] == "paused":
                    entry["resumed"] = client.post(f"/api/v1/sessions/{session_id}/resume").status_code == 200
            # as the runtime published it (the probe's own subscription): the backend learns of an end during its
            # absence only from the spool, later
            watchdog = probe.first_event(session_id, 0.0, {"watchdog"})
            if watchdog:  # the bus lost the commands for 40 ms and the device stopped itself: not the outage's doing
                entry["watchdog_stop"] = watchdog[1].message
                result[device_id] = entry
                continue
            stop = client.post(f"/api/v1/sessions/{session_id}/stop")
            try:
                wait_for(lambda: [e["kind"] for e in client.get(f"/api/v1/sessions/{session_id}/events").json()][-1:]
                         == ["stopped"], 15, "the recorded stop")
            except ScenarioError as exc:  # say how the session ended instead, and what the stop was told
                events = client.get(f"/api/v1/sessions/{session_id}/events").json()
                last = [f"{e['kind']}: {e['message']}" for e in events[-3:]]
                raise ScenarioError(f"{exc} of {device_id}'s session: the stop request answered {stop.status_code} "
                                    f"{stop.text[:200]}; its last events: {last}") from None
            recorded = client.get(f"/api/v1/sessions/{session_id}").json()
            seqs = _stored_seqs(stack, session_id)
            spool_batches, spool_samples = _spool_rows(stack, device_id, session_id)
            entry.update(batches=len(seqs), every_seq_once=seqs == list(range(spool_batches)),
                         samples_equal_spool=recorded["sample_count"] == spool_samples)
            result[device_id] = entry
    return result


def router_restart(stack: Stack, probe: BusProbe, device_id: str = "pvsed-1") -> dict:
    with stack.client() as client:
        session_id = _start_session(client, device_id)
    killed_at = time.time()
    os.kill(stack.pid("bus-router"), signal.SIGKILL)
    logs = stack.data_dir / "logs"
    device_noticed = wait_for(lambda: _first_log_line(logs / f"sim-{device_id}.log", killed_at,
                                                      r"protective_stop|watchdog"), 10, "the device's log")
    runtime_noticed = wait_for(lambda: _first_log_line(logs / f"runtime-{device_id}.log", killed_at,
                                                       r"lost|faulted|disappeared"), 10, "the runtime's log")
    wait_for(lambda: _healthy(stack) and _devices_online(stack), 40, "the bus back")
    back_at = time.time()
    with stack.client() as client:
        session = wait_for(lambda: (s := client.get(f"/api/v1/sessions/{session_id}").json())["status"]
                           in ("faulted", "stopped") and s, 15, "the session's end by policy")
        new_session = _start_session(client, device_id)
        client.post(f"/api/v1/sessions/{new_session}/stop")
    return {"device_noticed_after_kill": _check(device_noticed - killed_at, 1.0, "s"),
            "runtime_noticed_after_kill": _check(runtime_noticed - killed_at, 1.0, "s"),
            "bus_back_after_s": round(back_at - killed_at, 2),
            "session_status": session["status"], "fault_reason": session.get("fault_reason") or "",
            "new_session_after_restart": True}


def _healthy(stack: Stack) -> bool:
    import httpx

    try:
        return httpx.get(f"{stack.url}/api/v1/health", timeout=1.0).status_code == 200
    except httpx.HTTPError:
        return False


def _devices_online(stack: Stack) -> bool:
    with stack.client() as client:
        devices = client.get("/api/v1/devices").json()
    return all(d["online"] and d["runtime_online"] for d in devices if d["device_id"] in stack.devices)


SCENARIOS = {"kill_runtime": kill_runtime, "kill_device": kill_device, "backend_outage": backend_outage,
             "router_restart": router_restart}


def run(names: list[str] | None = None, data_dir: Path | None = None) -> dict:
    """Start a stack with two PVSED simulators, run the scenarios in order, stop it; name → result."""
    with tempfile.TemporaryDirectory() as tmp:
        stack = start_stack(data_dir or Path(tmp), devices=DEVICES)
        probe = None
        try:
            stack.wait_devices_ready()
            probe = BusProbe(stack)
            results = {}
            for name in names or list(SCENARIOS):
                print(f"fault: {name}…", file=sys.stderr, flush=True)
                results[name] = SCENARIOS[name](stack, probe)
            return results
        finally:
            if probe is not None:
                probe.close()
            stack.stop()


def print_table(results: dict) -> None:
    print(f"{'scenario':16s} {'figure':34s} {'measured':>12s} {'bound':>10s}  result")
    for name, result in results.items():
        for key, value in result.items():
            if isinstance(value, dict) and "measured" in value:
                print(f"{name:16s} {key:34s} {value['measured']:>10.4f} {value['unit']:1s} "
                      f"{value['bound']:>8.4f} {value['unit']:1s}  {'ok' if value['ok'] else 'MISSED'}")
            elif isinstance(value, dict):
                for sub, item in value.items():
                    print(f"{name:16s} {key + '.' + sub:34s} {str(item):>12s}")
            else:
                print(f"{name:16s} {key:34s} {str(value):>12s}")


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.fault_injection", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", default="", help=f"comma-separated scenarios (default all: {', '.join(SCENARIOS)})")
    args = parser.parse_args()
    names = [n.strip() for n in args.only.split(",") if n.strip()] or None
    unknown = [n for n in names or [] if n not in SCENARIOS]
    if unknown:
        parser.error(f"unknown scenario(s) {', '.join(unknown)}; choose from {', '.join(SCENARIOS)}")
    results = run(names)
    print_table(results)
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "fault_injection.json").write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
