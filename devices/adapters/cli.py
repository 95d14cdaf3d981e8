"""Command-line plumbing shared by the adapters: the bus options, logging, signals and the serve loop.

Every adapter CLI is ``parser = bus_parser(...)`` + its own options, then ``stop = setup(args)``, build the
model and the node (a ``ValueError`` there is a bad option or file: logged, exit 2 like argparse), and
``run(node, args, stop, detail)``. Endpoints and mode default to ``backend.settings.Settings()``
(REHAB_ZENOH_CONNECT, REHAB_ZENOH_MODE), as for the simulators. Logs to stderr: one line on start, one per
status change, one on exit (clock and command statistics). SIGTERM / SIGINT end the loop, undeclare, close
the session, exit 0.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

from devices.node.node import DeviceNode
from devices.sim.cli import _open_until_stopped  # the simulators' helper: SIGTERM works while a client waits

log = logging.getLogger("devices.adapters")


def bus_parser(prog: str, description: str, rate_hz: float = 500.0) -> argparse.ArgumentParser:
    """A parser with the options every device process has (id, rates, watchdog, bus, duration, logging)."""
    from backend.settings import Settings

    settings = Settings()
    parser = argparse.ArgumentParser(prog=prog, description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--id", required=True, help="device id on the bus, e.g. replay-1")
    parser.add_argument("--rate", type=float, default=rate_hz, help=f"control / state rate, Hz (default {rate_hz:g})")
    parser.add_argument("--watchdog-periods", type=int, default=20)
    parser.add_argument("--connect", default=settings.zenoh_connect, help="Zenoh endpoints to connect to")
    parser.add_argument("--listen", default="", help="Zenoh endpoints to listen on (default none)")
    parser.add_argument("--mode", default=settings.zenoh_mode, choices=("peer", "client"))
    parser.add_argument("--duration-s", type=float, default=None, help="stop after this many seconds")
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


def make_node(model, args: argparse.Namespace, physics_rate_hz: float | None = None) -> DeviceNode:
    """The node for ``model`` at ``--rate`` (physics = control rate unless given), status changes logged."""
    node = DeviceNode(model, args.id, rate_hz=args.rate, physics_rate_hz=physics_rate_hz or args.rate,
                      watchdog_periods=args.watchdog_periods)
    node.listeners.append(lambda old, new, reason: log.info(
        "device %s status %s -> %s%s", node.device_id, old, new, f" ({reason})" if reason else ""))
    return node


def run(node: DeviceNode, args: argparse.Namespace, stop: threading.Event, detail: str = "") -> int:
    """Open the bus, serve ``node`` in real time until stopped, log the start and exit lines; exit code 0."""
    from devices.node.runner import serve
    from devices.protocol.bus import open_session

    log.info("device %s started: kind=%s%s; rates control=%g Hz physics=%g Hz emg=%g Hz watchdog=%d periods; "
             "zenoh mode=%s connect=%s listen=%s", node.device_id, node.info.kind, f" {detail}" if detail else "",
             node.rate_hz, node.physics_rate_hz, node.info.emg_rate_hz, node.watchdog_periods, args.mode,
             args.connect or "-", args.listen or "-")
    session = _open_until_stopped(lambda: open_session(args.mode, args.listen, args.connect), stop)
    if session is None:  # asked to stop while still waiting for the bus (a client waits for its router)
        log.info("device %s stopped before the bus was reachable (%s %s)", node.device_id, args.mode, args.connect)
        return 0
    try:
        stats = serve(node, session, stop, duration_s=args.duration_s)
    finally:
        session.close()
    commands = {k: node.stats[k] for k in ("received", "applied", "ignored", "stale", "saturated")}
    log.info("device %s stopped: %s; commands %s dropped=%d %s", node.device_id, stats.line(),
             " ".join(f"{k}={v}" for k, v in commands.items()), node.drops.total, dict(node.drops.snapshot()))
    return 0
