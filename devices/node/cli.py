"""Command-line plumbing shared by every device process (simulators and adapters): the bus options,
logging, signals and the serve loop.

Every device CLI is ``parser = bus_parser(...)`` + its own options, then ``stop = setup(args)``, build the
model and the node (a ``ValueError`` there is a bad option or file: logged, exit 2 like argparse), and
``run(node, args, stop, detail)``. Endpoints and mode default to ``backend.settings.Settings()``
(REHAB_ZENOH_CONNECT, REHAB_ZENOH_MODE), as for the simulators. Logs to stderr: one line on start, one per
status change, one on exit (clock and command statistics). SIGTERM / SIGINT end the loop, undeclare, close
the session, exit 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import signal
import sys
import threading
import time

from devices.node.gcstats import GcPauses
from devices.node.node import DeviceNode

log = logging.getLogger("devices.node")


def open_until_stopped(opener, stop: threading.Event):
    """Open the session in a helper thread so SIGTERM still works while a client waits for its router.
    Returns the session, or None when ``stop`` was set first."""
    result: dict = {}

    def run():
        try:
            result["session"] = opener()
        except Exception as exc:  # reported in the main thread
            result["error"] = exc

    thread = threading.Thread(target=run, name="zenoh-open", daemon=True)
    thread.start()
    while thread.is_alive():
        thread.join(0.1)
        if stop.is_set() and thread.is_alive():
            return None
    if "error" in result:
        raise result["error"]
    session = result["session"]
    if stop.is_set():
        session.close()
        return None
    return session


def bus_parser(prog: str, description: str, rate_hz: float | None = 500.0) -> argparse.ArgumentParser:
    """A parser with the options every device process has (id, rates, watchdog, bus, duration, logging)."""
    from backend.settings import Settings

    settings = Settings()
    parser = argparse.ArgumentParser(prog=prog, description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--id", required=True, help="device id on the bus, e.g. replay-1")
    parser.add_argument("--rate", type=float, default=rate_hz,
                        help="control / state rate, Hz (default " + ("the kind's" if rate_hz is None else f"{rate_hz:g}") + ")")
    parser.add_argument("--watchdog-periods", type=int, default=20)
    parser.add_argument("--connect", default=settings.zenoh_connect, help="Zenoh endpoints to connect to")
    parser.add_argument("--listen", default="", help="Zenoh endpoints to listen on (default none)")
    parser.add_argument("--mode", default=settings.zenoh_mode, choices=("peer", "client"))
    parser.add_argument("--duration-s", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--stats-json", default=None, metavar="PATH",
                        help="on exit, write the clock's lateness statistics, the command timing (on-time ticks, "
                             "state → command latency), GC pauses and the process's CPU time as JSON")
    parser.add_argument("--log-level", default="INFO")
    return parser


def setup(args: argparse.Namespace) -> threading.Event:
    """Log to stderr at ``--log-level``; SIGTERM / SIGINT set the returned event."""
    logging.basicConfig(stream=sys.stderr, level=getattr(logging, args.log_level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
    signal.signal(signal.SIGINT, lambda signum, frame: stop.set())
    return stop


def estop_button_signals(model) -> None:
    """SIGUSR1 presses the model's E-stop input, SIGUSR2 releases it (``DeviceModel.estop_input``)."""
    def button(signum, _frame):
        model.estop_input = signum == signal.SIGUSR1

    signal.signal(signal.SIGUSR1, button)
    signal.signal(signal.SIGUSR2, button)


def make_node(model, args: argparse.Namespace, physics_rate_hz: float | None = None,
              rate_hz: float | None = None) -> DeviceNode:
    """The node for ``model`` at ``rate_hz`` or ``--rate`` (physics = control rate unless given), status
    changes logged."""
    rate = rate_hz or args.rate
    node = DeviceNode(model, args.id, rate_hz=rate, physics_rate_hz=physics_rate_hz or rate,
                      watchdog_periods=args.watchdog_periods)
    node.listeners.append(lambda old, new, reason: log.info(
        "device %s status %s -> %s%s", node.device_id, old, new, f" ({reason})" if reason else ""))
    return node


def write_stats(path: str, node: DeviceNode, stats, wall_s: float, cpu_s: float, gc_pauses: GcPauses | None = None) -> None:
    """The run's numbers for benchmarks: clock statistics, wall and CPU time (s), command counters, the
    command timing (``devices.node.timing``) and the GC pauses (``devices.node.gcstats``)."""
    report = {"device_id": node.device_id, "kind": node.info.kind, "rate_hz": node.rate_hz,
              "physics_rate_hz": node.physics_rate_hz, "wall_s": wall_s, "cpu_s": cpu_s,
              "cpu_fraction": cpu_s / wall_s if wall_s > 0 else 0.0, **dataclasses.asdict(stats),
              "commands": {k: node.stats[k] for k in ("received", "applied", "ignored", "stale", "saturated",
                                                      "watchdog_trips")},
              "status": node.status, "command_timing": node.timing.summary(),
              "gc": gc_pauses.summary() if gc_pauses is not None else None}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=2)


def run(node: DeviceNode, args: argparse.Namespace, stop: threading.Event, detail: str = "") -> int:
    """Open the bus, serve ``node`` in real time until stopped, log the start and exit lines; exit code 0."""
    from devices.node.runner import serve
    from devices.protocol.bus import open_session

    log.info("device %s started: kind=%s%s; rates control=%g Hz physics=%g Hz emg=%g Hz watchdog=%d periods; "
             "zenoh mode=%s connect=%s listen=%s", node.device_id, node.info.kind, f" {detail}" if detail else "",
             node.rate_hz, node.physics_rate_hz, node.info.emg_rate_hz, node.watchdog_periods, args.mode,
             args.connect or "-", args.listen or "-")
    session = open_until_stopped(lambda: open_session(args.mode, args.listen, args.connect), stop)
    if session is None:  # asked to stop while still waiting for the bus (a client waits for its router)
        log.info("device %s stopped before the bus was reachable (%s %s)", node.device_id, args.mode, args.connect)
        return 0
    wall0, cpu0 = time.monotonic(), time.process_time()
    gc_pauses = GcPauses()
    try:
        stats = serve(node, session, stop, duration_s=args.duration_s, gc_pauses=gc_pauses)
    finally:
        session.close()
    if getattr(args, "stats_json", None):
        write_stats(args.stats_json, node, stats, wall_s=time.monotonic() - wall0, cpu_s=time.process_time() - cpu0,
                    gc_pauses=gc_pauses)
    commands = {k: node.stats[k] for k in ("received", "applied", "ignored", "stale", "saturated")}
    log.info("device %s stopped: %s; commands %s dropped=%d %s", node.device_id, stats.line(),
             " ".join(f"{k}={v}" for k, v in commands.items()), node.drops.total, dict(node.drops.snapshot()))
    return 0
