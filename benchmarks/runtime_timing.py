"""The control runtime's timing over the bus: device and runtime in separate processes, a Zenoh router
between them, as ``make run`` starts them.

Per scenario (``SCENARIOS``: the PVSED at 1 kHz under ``tpi``, the cable arm at 500 Hz under
``prescribed_performance``), each (a) alone and (b) with two more device + runtime pairs of the same kind
running sessions at the same time, for ``seconds`` of session each. Processes: ``python -m
devices.protocol.router``, ``python -m devices.sim KIND --rate HZ`` and ``python -m controllers.runtime``
per pair, fresh for every scenario; the session is started with a ``RuntimeRequest(op="start")`` query as
the backend sends it, stopped with ``op="stop"``, then the processes get SIGTERM and write their
``--stats-json``.

Figures (the measured pair; ``other_sessions`` summarises the extra pairs):
- ``on_time_ratio``: ticks k+1 at which the device applied the command answering state k, over the ticks
  judged (``devices.node.timing``: active periods only, from the first command of the session);
  ``longest_late_run``: the most late ticks in a row (the device's watchdog trips at 20);
- ``latency_round_trip_ms`` p50 / p99 / max: state k published → first command answering k received, both
  stamped in the device process (one clock): a **round trip** device → router → runtime → router → device;
- ``ping_pong_round_trip_ms``: the baseline, measured in the same run through the same router between
  two plain processes (this module's ``ping`` / ``pong`` roles): a state-sized message (264 B) at 1 kHz,
  published as the device publishes states, answered with a command-sized one (177 B) from the
  subscriber's callback, published as the runtime publishes commands. Round trip against round trip:
  ``latency_vs_ping_pong`` is latency / ping-pong at p50 and p99 (goal ≤ 1.5);
- ``cpu_cores``: user + sys CPU seconds per wall second of the session window (``/proc/PID/stat``) of the
  router, the device and the runtime;
- ``gc_pauses``: count, total and longest collection in the device and the runtime (``gc.callbacks``,
  ``devices.node.gcstats``; from the end of start-up on, so mostly the session).

What is done for the timing, and is measured here as it is: every process freezes its start-up heap
(``gc.freeze()`` in ``devices.node.runner.serve`` and ``RuntimeNode.start``) and allocates little per tick,
so collections are rare and short; states go out ``express`` at DATA_HIGH with congestion control DROP
(``devices.node.transport``), so a state is never held for batching and a slow runtime never stalls the
device clock; the runtime publishes telemetry as ~50 batches a second rather than a message per tick; the
device clock sleeps to absolute deadlines and catches up after a stall; and every process here runs under
``REHAB_REALTIME=spread`` (``devices.node.realtime``: SCHED_FIFO, or a lower niceness where that is not
permitted, on every CPU), as the launcher starts several devices.

What limits it: the budget for a round trip is one control period minus the device's own work in the tick
(physics and publication run between the state and the next intake) — about 0.8 ms at 1 kHz; a Python
round trip through a Python router is 0.4–0.5 ms at the median but several ms at p99 on a 2-core VM, where
three 1 kHz pairs plus the router share two cores. The runtime hands each state from Zenoh's callback
thread to its loop thread through a queue (one more thread wake-up than the ping-pong's answer from the
callback) and publishes commands with the default publisher (not ``express``); both are in
``controllers.runtime.node`` and show as the ratio to the ping-pong.

``python -m benchmarks --only runtime_timing [--quick]`` runs it; ``--quick`` is a smoke run (a few seconds
per scenario).
"""

from __future__ import annotations

import gc
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = (  # (name, simulator kind, control rate Hz, controller)
    ("pvsed_1khz_tpi", "pvsed", 1000.0, "tpi"),
    ("cable_arm_500hz_ppc", "cable_arm", 500.0, "prescribed_performance"),
)
EXTRA_PAIRS = 2  # the "with two more sessions" variant
PATIENT = {"code": "BENCH-1", "mass_kg": 63.0, "height_m": 1.66, "forearm_length_m": 0.43,
           "affected_side": "left", "rom_min_rad": 0.17, "rom_max_rad": 2.27}  # the demo patient (backend.seed)
REALTIME = "spread"  # REHAB_REALTIME for every process, as the launcher starts several devices
PING_BYTES, PONG_BYTES, PING_RATE_HZ = 264, 177, 1000.0  # a PVSED state, a command, the 1 kHz loop
GOAL_ON_TIME = 0.99
GOAL_LATENCY_RATIO = 1.5
READY_TIMEOUT_S = 90.0


def _progress(message: str) -> None:
    print(f"[runtime_timing] {message}", file=sys.stderr, flush=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu_seconds(pid: int) -> float | None:
    """user + sys CPU seconds of a live process (Linux), None when unreadable."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime (fields 14, 15)


def _policy(pid: int) -> str:
    try:
        policy = os.sched_getscheduler(pid)
    except (OSError, AttributeError):
        return "unknown"
    return {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_OTHER: "SCHED_OTHER"}.get(policy, str(policy))


class _Children:
    """The child processes of one scenario; ``stop`` sends SIGTERM (they then write their stats), kills
    what does not end."""

    def __init__(self, logs: Path):
        self.logs = logs
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, args: list[str]) -> subprocess.Popen:
        env = {**os.environ, "REHAB_REALTIME": os.environ.get("REHAB_BENCH_REALTIME", REALTIME)}
        with open(self.logs / f"{name}.log", "wb") as log:
            proc = subprocess.Popen([sys.executable, "-m", *args], cwd=REPO, env=env, stdout=log,
                                    stderr=subprocess.STDOUT)
        self.procs.append((name, proc))
        return proc

    def log_tail(self, name: str, chars: int = 3000) -> str:
        path = self.logs / f"{name}.log"
        return path.read_text(errors="replace")[-chars:] if path.exists() else ""

    def check_alive(self) -> None:
        for name, proc in self.procs:
            if proc.poll() is not None:
                raise RuntimeError(f"{name} exited early ({proc.returncode}):\n{self.log_tail(name)}")

    def stop(self, names: list[str] | None = None, timeout: float = 15.0) -> None:
        chosen = [(n, p) for n, p in self.procs if names is None or n in names]
        for _, proc in chosen:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for _, proc in chosen:
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _wait_listening(port: int, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.1)
    raise RuntimeError(f"the router did not listen on port {port} within {timeout:g} s")


def _ask(session, device_id: str, request, timeout: float = 10.0):
    """One RuntimeRequest → its RuntimeReply, None when no runtime answered."""
    from devices.protocol import decode, encode, keys

    key = keys.runtime_control(device_id)
    for reply in session.get(key, payload=encode(request), timeout=timeout):
        if reply.ok is not None:
            return decode(key, reply.ok.payload.to_bytes())
    return None


def _wait_ready(session, device_ids: list[str], children: _Children) -> None:
    """Until every runtime answers and sees its device online."""
    from devices.protocol import RuntimeRequest

    deadline = time.monotonic() + READY_TIMEOUT_S
    pending = list(device_ids)
    while pending:
        children.check_alive()
        if time.monotonic() > deadline:
            raise RuntimeError(f"runtimes not ready after {READY_TIMEOUT_S:g} s: {pending}")
        reply = _ask(session, pending[0], RuntimeRequest(op="status"), timeout=2.0)
        if reply is not None and reply.status.device_online and reply.status.device_status:
            pending.pop(0)
        else:
            time.sleep(0.1)


def _start_session(session, device_id: str, controller: str, kind: str) -> None:
    from devices.protocol import RuntimeRequest

    patient = dict(PATIENT)
    request = RuntimeRequest(op="start", session_id=f"{device_id}-s1", controller=controller, params={},
                             patient=patient)
    reply = _ask(session, device_id, request)
    if reply is None or not reply.ok:
        raise RuntimeError(f"session on {device_id} did not start: "
                           f"{reply.code + ': ' + reply.error if reply else 'no answer from the runtime'}")


def _stop_session(session, device_id: str):
    from devices.protocol import RuntimeRequest

    return _ask(session, device_id, RuntimeRequest(op="stop", session_id=f"{device_id}-s1", reason="benchmark done"))


def _read(path: Path, what: str, children: _Children, name: str) -> dict:
    if not path.exists():
        raise RuntimeError(f"{what} wrote no statistics ({path.name}):\n{children.log_tail(name)}")
    return json.loads(path.read_text())


def _gc(stats: dict | None) -> dict:
    if not stats:
        return {}
    return {"count": stats["count"], "total_ms": round(stats["total_ms"], 3), "max_ms": round(stats["max_ms"], 3),
            "over_1ms": stats["over_1ms"]}


# --- the raw ping-pong baseline -------------------------------------------------------------------------

def _ping_pong(endpoint: str, seconds: float, tmp: Path) -> dict:
    children = _Children(tmp)
    out = tmp / "ping.json"
    key = f"bench/pingpong/{uuid.uuid4().hex[:8]}"
    try:
        children.start("pong", ["benchmarks.runtime_timing", "pong", "--connect", endpoint, "--key", key])
        ping = children.start("ping", ["benchmarks.runtime_timing", "ping", "--connect", endpoint, "--key", key,
                                       "--seconds", str(seconds), "--out", str(out)])
        try:
            ping.wait(seconds + READY_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"the ping process did not finish:\n{children.log_tail('ping')}") from None
        if ping.returncode != 0 or not out.exists():
            raise RuntimeError(f"ping failed ({ping.returncode}):\n{children.log_tail('ping')}\n"
                               f"{children.log_tail('pong')}")
    finally:
        children.stop()
    return json.loads(out.read_text())


def _ping_role(connect: str, key: str, seconds: float, out: str) -> int:
    import threading

    import numpy as np

    from devices.node import realtime
    from devices.protocol.bus import open_session, publisher_qos

    session = open_session("client", connect=connect)
    n = int(round(seconds * PING_RATE_HZ))
    sent = np.zeros(n)
    rtt = np.full(n, np.nan)
    ready = threading.Event()
    now = time.perf_counter

    def on_pong(sample) -> None:
        t = now()
        k = int.from_bytes(sample.payload.to_bytes()[:8], "little", signed=True)
        if k < 0:
            ready.set()
        elif k < n and rtt[k] != rtt[k]:  # NaN: the first answer
            rtt[k] = t - sent[k]

    publisher = session.declare_publisher(f"{key}/ping", **publisher_qos("state"))  # as a device state
    subscriber = session.declare_subscriber(f"{key}/pong", on_pong)
    pad = bytes(PING_BYTES - 8)
    deadline = time.monotonic() + READY_TIMEOUT_S
    while not ready.wait(0.1):  # until the pong side answers
        if time.monotonic() > deadline:
            print("no answer from the pong process", file=sys.stderr)
            return 1
        publisher.put((-1).to_bytes(8, "little", signed=True) + pad)
    realtime.apply_requested()
    gc.collect()
    gc.freeze()
    cpu0, wall0 = time.process_time(), time.monotonic()
    start = now()
    period = 1.0 / PING_RATE_HZ
    for k in range(n):
        remaining = start + k * period - now()
        if remaining > 0:
            time.sleep(remaining)
        sent[k] = now()
        publisher.put(k.to_bytes(8, "little", signed=True) + pad)
    time.sleep(0.5)  # the last answers
    cpu, wall = time.process_time() - cpu0, time.monotonic() - wall0
    subscriber.undeclare()
    session.close()
    got = rtt[~np.isnan(rtt)]
    if not len(got):
        print("no round trip measured", file=sys.stderr)
        return 1
    report = {"rate_hz": PING_RATE_HZ, "ping_bytes": PING_BYTES, "pong_bytes": PONG_BYTES, "sent": n,
              "answered": int(len(got)), "lost": int(n - len(got)),
              "p50_ms": float(np.percentile(got, 50)) * 1e3, "p99_ms": float(np.percentile(got, 99)) * 1e3,
              "max_ms": float(got.max()) * 1e3, "cpu_fraction": cpu / wall}
    Path(out).write_text(json.dumps(report))
    return 0


def _pong_role(connect: str, key: str) -> int:
    import threading

    from devices.node import realtime
    from devices.protocol.bus import open_session, publisher_qos

    session = open_session("client", connect=connect)
    publisher = session.declare_publisher(f"{key}/pong", **publisher_qos("command"))  # as the runtime's commands

    def on_ping(sample) -> None:
        publisher.put(sample.payload.to_bytes()[:PONG_BYTES])

    subscriber = session.declare_subscriber(f"{key}/ping", on_ping)
    realtime.apply_requested()
    gc.collect()
    gc.freeze()
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    done.wait()
    subscriber.undeclare()
    session.close()
    return 0


# --- one scenario -----------------------------------------------------------------------------------------

def _scenario(session, router: subprocess.Popen, endpoint: str, kind: str, rate_hz: float, controller: str,
              pairs: int, seconds: float, tmp: Path) -> dict:
    children = _Children(tmp)
    ids = [f"bench-{kind.replace('_', '-')}-{i + 1}" for i in range(pairs)]
    try:
        for device_id in ids:
            children.start(f"device-{device_id}", [
                "devices.sim", kind, "--id", device_id, "--rate", f"{rate_hz:g}", "--mode", "client",
                "--connect", endpoint, "--stats-json", str(tmp / f"device-{device_id}.json"),
                "--log-level", "WARNING"])
            children.start(f"runtime-{device_id}", [
                "controllers.runtime", "--device", device_id, "--mode", "client", "--connect", endpoint,
                "--spool-dir", str(tmp / "spool"), "--stats-json", str(tmp / f"runtime-{device_id}.json")])
        _wait_ready(session, ids, children)
        measured = ids[0]
        for device_id in ids[1:] + ids[:1]:  # the measured session last: its window has the others running
            _start_session(session, device_id, controller, kind)
        pids = {"router": router.pid, **{name: proc.pid for name, proc in children.procs}}
        policies = {"router": _policy(router.pid), "device": _policy(pids[f"device-{measured}"]),
                    "runtime": _policy(pids[f"runtime-{measured}"])}
        cpu0, wall0 = {name: _cpu_seconds(pid) for name, pid in pids.items()}, time.monotonic()
        time.sleep(seconds)
        cpu1, wall = {name: _cpu_seconds(pid) for name, pid in pids.items()}, time.monotonic() - wall0
        children.check_alive()
        stop_replies = {device_id: _stop_session(session, device_id) for device_id in ids}
        children.stop([f"runtime-{d}" for d in ids])
        children.stop()
        device = {d: _read(tmp / f"device-{d}.json", f"device {d}", children, f"device-{d}") for d in ids}
        runtime = {d: _read(tmp / f"runtime-{d}.json", f"runtime {d}", children, f"runtime-{d}") for d in ids}
    finally:
        children.stop()

    def cpu(name: str) -> float | None:
        if cpu0.get(name) is None or cpu1.get(name) is None:
            return None
        return round((cpu1[name] - cpu0[name]) / wall, 3)

    def timing(device_id: str) -> dict:
        t = device[device_id]["command_timing"]
        reply = stop_replies[device_id]
        return {"on_time_ratio": round(t["on_time_ratio"], 5), "ticks_judged": t["ticks_judged"],
                "late_ticks": t["late"], "longest_late_run": t["longest_late_run"],
                "latency_round_trip_ms": {"p50": round(t["latency_p50_ms"], 3), "p99": round(t["latency_p99_ms"], 3),
                                          "max": round(t["latency_max_ms"], 3)},
                "unanswered_states": t["unanswered"],
                "states_missed_at_runtime": runtime[device_id]["states_missed"],
                "watchdog_trips": device[device_id]["commands"].get("watchdog_trips", 0),
                "latency_samples": t["latency_samples"],
                "session_stopped_cleanly": bool(reply is not None and reply.ok),
                "session_fault": (reply.status.fault or "none") if reply is not None else "no answer to stop"}

    d, r = device[measured], runtime[measured]
    result = {"devices": pairs, "controller": controller, "rate_hz": rate_hz, "session_s": round(wall, 2),
              **timing(measured),
              "cpu_cores": {"router": cpu("router"), "device": cpu(f"device-{measured}"),
                            "runtime": cpu(f"runtime-{measured}")},
              "gc_pauses": {"device": _gc(d.get("gc")), "runtime": _gc(r.get("gc"))},
              "device_clock": {"lateness_p99_ms": round(d["lateness_p99_ms"], 3),
                               "lateness_max_ms": round(d["lateness_max_ms"], 3), "overruns": d["overruns"]},
              "scheduling": policies}
    if pairs > 1:
        result["cpu_cores"]["all_processes"] = round(sum(cpu(n) or 0.0 for n in pids), 3)
        result["other_sessions"] = {}
        for device_id in ids[1:]:
            t = timing(device_id)
            result["other_sessions"][device_id] = {
                "on_time_ratio": t["on_time_ratio"], "longest_late_run": t["longest_late_run"],
                "latency_p50_ms": t["latency_round_trip_ms"]["p50"], "latency_p99_ms": t["latency_round_trip_ms"]["p99"],
                "watchdog_trips": t["watchdog_trips"], "session_fault": t["session_fault"]}
    return result


def _judge(result: dict, ping: dict) -> None:
    lat = result["latency_round_trip_ms"]
    ratio = {"p50": round(lat["p50"] / max(ping["p50_ms"], 1e-6), 2), "p99": round(lat["p99"] / max(ping["p99_ms"], 1e-6), 2)}
    result["latency_vs_ping_pong"] = ratio
    result["goal_on_time_ratio"] = GOAL_ON_TIME
    result["meets_on_time_goal"] = bool(result["on_time_ratio"] >= GOAL_ON_TIME)
    result["goal_latency_vs_ping_pong"] = GOAL_LATENCY_RATIO
    measured = result["latency_samples"] > 0
    result["meets_latency_goal_p50"] = bool(measured and ratio["p50"] <= GOAL_LATENCY_RATIO)
    result["meets_latency_goal_p99"] = bool(measured and ratio["p99"] <= GOAL_LATENCY_RATIO)


def run(seconds: float = 60.0, scenarios=SCENARIOS, work_dir: str | None = None) -> dict:
    """Every scenario for ``seconds`` of session; ``work_dir``: keep the processes' logs and statistics
    there (default a temporary folder, removed)."""
    from devices.protocol.bus import open_session

    port = _free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    results: dict = {"session_s": seconds, "realtime": REALTIME,
                     "latency_is": "round trip, device clock: state published -> first command answering it received"}
    with tempfile.TemporaryDirectory(prefix="rehab-runtime-timing-") as tmp_name:
        tmp = Path(work_dir or tmp_name)
        tmp.mkdir(parents=True, exist_ok=True)
        router_log = open(tmp / "router.log", "wb")
        router = subprocess.Popen([sys.executable, "-m", "devices.protocol.router", "--listen", endpoint], cwd=REPO,
                                  env={**os.environ, "REHAB_REALTIME": os.environ.get("REHAB_BENCH_REALTIME", REALTIME)}, stdout=router_log,
                                  stderr=subprocess.STDOUT)
        session = None
        try:
            _wait_listening(port)
            session = open_session("client", connect=endpoint)
            _progress(f"router on {endpoint}; raw Zenoh ping-pong through it for {seconds:g} s…")
            ping = _ping_pong(endpoint, seconds, tmp)
            results["ping_pong_round_trip_ms"] = {k: round(ping[k], 3) for k in ("p50_ms", "p99_ms", "max_ms")}
            results["ping_pong_round_trip_ms"].update(
                {k: ping[k] for k in ("rate_hz", "ping_bytes", "pong_bytes", "sent", "lost")})
            _progress(f"ping-pong round trip p50 {ping['p50_ms']:.3f} ms p99 {ping['p99_ms']:.3f} ms "
                      f"max {ping['max_ms']:.3f} ms")
            for name, kind, rate, controller in scenarios:
                for pairs, label in ((1, "alone"), (1 + EXTRA_PAIRS, f"with_{EXTRA_PAIRS}_more_sessions")):
                    _progress(f"{name} {label}: {pairs} device + runtime pair(s), {seconds:g} s of session…")
                    began = time.monotonic()
                    sub = tmp / f"{name}-{label}"
                    sub.mkdir(exist_ok=True)
                    result = _scenario(session, router, endpoint, kind, rate, controller, pairs, seconds, sub)
                    _judge(result, ping)
                    results[f"{name}_{label}"] = result
                    lat = result["latency_round_trip_ms"]
                    _progress(f"  on time {100 * result['on_time_ratio']:.2f} % (longest late run "
                              f"{result['longest_late_run']}), latency p50 {lat['p50']:.3f} / p99 {lat['p99']:.3f} / "
                              f"max {lat['max']:.3f} ms, cpu {result['cpu_cores']}, fault {result['session_fault']} "
                              f"({time.monotonic() - began:.0f} s)")
        finally:
            if session is not None:
                session.close()
            if router.poll() is None:
                router.send_signal(signal.SIGTERM)
            try:
                router.wait(10)
            except subprocess.TimeoutExpired:
                router.kill()
                router.wait()
            router_log.close()
    return results


def main(argv: list[str] | None = None) -> int:
    """The helper roles of the ping-pong baseline (started by ``run``)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m benchmarks.runtime_timing")
    parser.add_argument("role", choices=("ping", "pong"))
    parser.add_argument("--connect", required=True)
    parser.add_argument("--key", required=True)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--out", default="")
    args = parser.parse_args(argv)
    if args.role == "ping":
        return _ping_role(args.connect, args.key, args.seconds, args.out)
    return _pong_role(args.connect, args.key)


if __name__ == "__main__":
    raise SystemExit(main())
