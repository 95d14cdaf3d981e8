"""The device node as a real process on a real Zenoh bus (``python -m devices.sim``).

Each test listens on its own free TCP port in its own session and starts the device with ``--connect`` to
it. Children are always killed in the fixture's finally.
"""

from __future__ import annotations

import gc
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from devices.protocol import keys
from devices.protocol.bus import open_session
from devices.protocol.codec import decode, encode
from devices.protocol.messages import Command, DeviceControlRequest, DeviceInfo, DeviceState, InfoRequest

pytestmark = pytest.mark.bus

REPO = Path(__file__).resolve().parents[3]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Device:
    def __init__(self, session: zenoh.Session, proc: subprocess.Popen, device_id: str, log: Path):
        self.session, self.proc, self.id, self.log = session, proc, device_id, log

    def query(self, key: str, payload: bytes, timeout: float = 2.0):
        for reply in self.session.get(key, payload=payload, timeout=timeout):
            if reply.ok is not None:
                return decode(key, reply.ok.payload.to_bytes())
        return None

    def control(self, op: str, reason: str = ""):
        return self.query(keys.device_control(self.id), encode(DeviceControlRequest(op=op, reason=reason)))

    def wait_ready(self, timeout: float = 30.0) -> DeviceInfo:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"device exited early ({self.proc.returncode}): {self.log.read_text()}")
            info = self.query(keys.device_info(self.id), encode(InfoRequest()), timeout=0.5)
            if info is not None:
                return info
            time.sleep(0.1)
        raise AssertionError(f"device did not answer its info query: {self.log.read_text()}")


@pytest.fixture
def start_device(tmp_path):
    started: list[tuple[subprocess.Popen, zenoh.Session]] = []

    def start(kind: str, device_id: str, *extra: str) -> Device:
        port = free_port()
        session = open_session("peer", listen=f"tcp/127.0.0.1:{port}")
        log = tmp_path / f"{device_id}.log"
        cmd = [sys.executable, "-m", "devices.sim", kind, "--id", device_id,
               "--connect", f"tcp/127.0.0.1:{port}", "--mode", "peer", "--seed", "1", *extra]
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=log.open("w"))
        started.append((proc, session))
        return Device(session, proc, device_id, log)

    try:
        yield start
    finally:
        for proc, session in started:
            if proc.poll() is None:
                proc.kill()
                proc.wait(5)
            session.close()


def test_watchdog_with_real_processes(start_device):
    device = start_device("pvsed", "pvsed-wd", "--patient", "moderate")
    info = device.wait_ready()
    assert info.kind == "pvsed" and info.rate_hz == 500.0 and info.watchdog_periods == 20
    period = 1.0 / info.rate_hz

    lock = threading.Lock()
    states: list[tuple[float, DeviceState]] = []
    sent = {"seq": -1, "wall": 0.0, "on": True}
    publisher = device.session.declare_publisher(keys.device_command(device.id), express=True)

    def on_state(sample: zenoh.Sample) -> None:  # a minimal runtime: answer every active state
        state = decode(keys.device_state(device.id), sample.payload.to_bytes())
        received = time.perf_counter()
        with lock:
            states.append((received, state))
            if sent["on"] and state.status == "active":
                seq = sent["seq"] + 1
                publisher.put(encode(Command(device_id=device.id, seq=seq, state_seq=state.seq,
                                             motor_torque=[0.0], stiffness=[30.0])))
                sent["seq"], sent["wall"] = seq, time.perf_counter()

    subscriber = device.session.declare_subscriber(keys.device_state(device.id), on_state)
    # this process plays the runtime: a GC pause of > 40 ms here (big heaps left by earlier tests) would
    # starve the device of commands and trip its watchdog early — correctly, but not what is tested here
    gc.collect()
    gc.disable()
    try:
        reply = device.control("activate", "watchdog test")
        assert reply.ok and reply.status == "active", reply
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:  # ≈ 1 s on an idle machine; a loaded one gets more time
            time.sleep(0.05)
            with lock:
                if sent["seq"] > 300:
                    break
        with lock:
            sent["on"] = False
            last_seq, last_wall = sent["seq"], sent["wall"]
        deadline = time.monotonic() + 3.0
        stop = None
        while stop is None and time.monotonic() < deadline:
            time.sleep(0.01)
            with lock:
                stop = next(((w, s) for w, s in states if s.status == "protective_stop"), None)
        assert stop is not None, "the device never reported its protective stop"
    finally:
        gc.enable()
        subscriber.undeclare()
        publisher.undeclare()

    stop_wall, stop_state = stop
    with lock:
        seen = [s for _, s in states]
    assert last_seq > 200
    arrival = next((s for s in seen if s.last_command_seq == last_seq and s.missed_periods == 0), None)
    assert arrival is not None, (last_seq, [(s.seq, s.status, s.last_command_seq, s.missed_periods) for s in seen[-40:]])
    active = [s for s in seen if s.status == "active"]
    assert all(s.seq < stop_state.seq for s in active)  # no early trip while commands flowed
    latency = stop_state.t - arrival.t  # device clock
    assert latency <= 20 * period + 0.010
    assert latency >= 20 * period - 1e-9
    assert stop_state.reason.startswith("watchdog") and stop_state.last_command_seq == last_seq
    wall_latency = stop_wall - last_wall
    assert wall_latency < 20 * period + 0.2  # generous: a loaded CI machine
    missed = [s.missed_periods for s in active if active[0].seq + 5 < s.seq <= arrival.seq]
    assert max(missed) < 20
    print(f"\nwatchdog: device-clock latency {latency * 1e3:.1f} ms, wall latency {wall_latency * 1e3:.1f} ms, "
          f"{last_seq + 1} commands, max missed periods while commanding {max(missed)}")


def test_mock_device_over_the_bus_garbage_lifecycle_and_clean_shutdown(start_device):
    device = start_device("mock", "mock-bus")
    info = device.wait_ready()
    assert info.kind == "mock"
    session = device.session
    alive_events: list[zenoh.SampleKind] = []
    liveliness = session.liveliness().declare_subscriber(keys.device_alive(device.id),
                                                         lambda s: alive_events.append(s.kind), history=True)
    assert list(session.liveliness().get(keys.device_alive(device.id), timeout=1.0))

    # thousands of random and truncated payloads on the command key: dropped and counted, never a crash
    garbage = session.declare_publisher(keys.device_command(device.id),
                                        congestion_control=zenoh.CongestionControl.BLOCK)
    rng = np.random.default_rng(3)
    valid = encode(Command(device_id=device.id, seq=0, state_seq=0, position=[0.7]))
    n_garbage = 3000
    for i in range(n_garbage):
        payload = rng.bytes(int(rng.integers(0, 120))) if i % 2 else valid[: int(rng.integers(0, len(valid)))]
        garbage.put(payload)

    states: list[DeviceState] = []
    seq = {"n": 0}

    def on_state(sample):
        state = decode(keys.device_state(device.id), sample.payload.to_bytes())
        states.append(state)
        if state.status == "active" and seq["n"] < 300:
            seq["n"] += 1
            garbage.put(encode(Command(device_id=device.id, seq=seq["n"], state_seq=state.seq,
                                       position=[0.7], stiffness=[40.0])))

    subscriber = session.declare_subscriber(keys.device_state(device.id), on_state)
    try:
        assert device.control("activate").ok
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and not any(s.q == [0.7] and s.stiffness == [40.0] for s in states):
            time.sleep(0.01)
        assert any(s.q == [0.7] and s.stiffness == [40.0] for s in states), "mock did not echo the command"
        assert device.control("estop", "bus test").status == "estop"
        reply = device.control("activate")
        assert (reply.ok, reply.error) == (False, "device is in estop; send reset first")
        assert device.control("reset").status == "inactive"
        assert device.wait_ready().kind == "mock"  # still answering after all that
    finally:
        subscriber.undeclare()
        garbage.undeclare()

    device.proc.send_signal(signal.SIGTERM)
    assert device.proc.wait(10) == 0
    deadline = time.monotonic() + 3.0
    while zenoh.SampleKind.DELETE not in alive_events and time.monotonic() < deadline:
        time.sleep(0.02)
    liveliness.undeclare()
    assert zenoh.SampleKind.DELETE in alive_events  # the token went away with the process

    log = device.log.read_text()
    lines = log.splitlines()
    start = next(line for line in lines if "started" in line)
    assert "device mock-bus started: kind=mock" in start and "control=500 Hz physics=1000 Hz" in start
    assert "connect=tcp/127.0.0.1:" in start
    assert "status inactive -> active" in log and "status active -> estop (estop: bus test)" in log
    assert "status estop -> inactive" in log
    final = next(line for line in lines if "stopped:" in line)
    assert f"dropped={n_garbage}" in final


def test_sigint_while_a_client_still_waits_for_its_router_exits_0(tmp_path):
    port = free_port()  # nobody listens there
    log = tmp_path / "waiting.log"
    proc = subprocess.Popen([sys.executable, "-m", "devices.sim", "mock", "--id", "waiting-1",
                             "--mode", "client", "--connect", f"tcp/127.0.0.1:{port}"], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=log.open("w"))
    try:
        deadline = time.monotonic() + 20
        while "started" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(10) == 0
        assert "stopped before the bus was reachable" in log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)


def test_the_estop_button_latches_the_device_until_released_and_reset(start_device):
    device = start_device("mock", "mock-estop")
    device.wait_ready()
    latest: dict = {}
    subscriber = device.session.declare_subscriber(
        keys.device_state(device.id), lambda s: latest.update(state=decode(keys.device_state(device.id),
                                                                           s.payload.to_bytes())))

    def wait_status(status: str) -> DeviceState:
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            state = latest.get("state")
            if state is not None and state.status == status:
                return state
            time.sleep(0.01)
        raise AssertionError(f"device never reported {status}; last {latest.get('state')}")

    try:
        assert device.control("activate").status == "active"
        wait_status("active")
        device.proc.send_signal(signal.SIGUSR1)  # press
        assert wait_status("estop").reason == "estop: the E-stop button was pressed"
        refused = device.control("reset")
        assert not refused.ok and refused.error == "the E-stop button is still pressed; release it first"
        assert refused.status == "estop"
        device.proc.send_signal(signal.SIGUSR2)  # release
        time.sleep(0.05)
        assert device.control("reset").status == "inactive"
        assert device.control("activate").status == "active"
    finally:
        subscriber.undeclare()


def test_configure_over_the_bus_changes_the_patient_of_a_running_simulator(start_device):
    device = start_device("pvsed", "pvsed-cfg", "--patient", "mild")
    assert device.wait_ready().extra["patient_profile"] == "mild"
    payload = encode(DeviceControlRequest(op="configure", config={"patient": "flaccid", "schedule": "passive"}))
    reply = device.query(keys.device_control(device.id), payload)
    assert reply.ok and reply.op == "configure" and reply.status == "inactive", reply
    info = device.query(keys.device_info(device.id), encode(InfoRequest()))
    assert info.extra["patient_profile"] == "flaccid" and info.extra["impairment"] == 1.0
    refused = device.query(keys.device_control(device.id),
                           encode(DeviceControlRequest(op="configure", config={"patient": "nobody"})))
    assert not refused.ok and "unknown patient profile 'nobody'" in refused.error
