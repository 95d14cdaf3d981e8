"""``python -m devices.sim``: run a simulated device node on the bus.

    python -m devices.sim KIND --id ID [--patient P] [--schedule S] [--rate HZ] [--physics-rate HZ]
        [--seed N] [--load-kg KG] [--set NAME=VALUE ...] [--device-set NAME=VALUE ...]
        [--hum-mv 0] [--mains-hz 50] [--watchdog-periods 20] [--duration-s S]
        [--connect tcp/127.0.0.1:7447] [--listen ENDPOINTS] [--mode peer|client] [--log-level INFO]

KIND is one of ``devices.sim.kinds.KINDS`` (pvsed, end_effector, cable_arm, mock). ``--set`` overrides a
field of the virtual patient's affected arm (e.g. ``--set delay_s=0.3``), ``--device-set`` a kind-specific
option (e.g. ``--device-set imu_rate_hz=100``). Endpoints and mode default to ``backend.settings.Settings()``
(REHAB_ZENOH_CONNECT, REHAB_ZENOH_MODE). Logs to stderr: one line on start, one per status change, one on
exit (clock and command statistics). SIGTERM / SIGINT end the loop, undeclare, close the session, exit 0.
SIGUSR1 presses the simulated device's E-stop button (the device latches ``estop``), SIGUSR2 releases it
(``reset`` is refused while it is pressed).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import json
import logging
import signal
import sys
import threading
import time

from devices.node.node import DeviceNode
from devices.sim.kinds import KINDS, SimOptions, build_model, kind

log = logging.getLogger("devices.sim")


def _open_until_stopped(opener, stop: threading.Event):
    """Open the session in a helper thread so SIGTERM still works while a client waits for its router."""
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


def _assignment(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` → (name, value); the value is a Python literal (number, tuple …) or else a string."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        parsed: object = ast.literal_eval(value.strip())
    except (ValueError, SyntaxError):
        parsed = value.strip()
    return name.strip(), parsed


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from backend.settings import Settings
    from devices.sim.patient.profiles import PROFILES, SCHEDULES

    settings = Settings()
    parser = argparse.ArgumentParser(prog="python -m devices.sim", description="Run a simulated device node.")
    parser.add_argument("kind", choices=list(KINDS), help="; ".join(f"{k}: {v.summary}" for k, v in KINDS.items()))
    parser.add_argument("--id", required=True, help="device id on the bus, e.g. pvsed-1")
    parser.add_argument("--patient", default=settings.sim_patient, choices=list(PROFILES),
                        help="virtual patient profile (default REHAB_SIM_PATIENT)")
    parser.add_argument("--schedule", default="active", choices=list(SCHEDULES), help="behaviour schedule")
    parser.add_argument("--load-kg", type=float, default=0.0, help="load in the healthy hand (kg)")
    parser.add_argument("--set", dest="patient_params", type=_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="override a virtual-patient parameter")
    parser.add_argument("--device-set", dest="device_params", type=_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="override a kind-specific device option")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rate", type=float, default=None, help="control / state rate, Hz (kind default)")
    parser.add_argument("--physics-rate", type=float, default=None, help="physics rate, Hz (kind default)")
    parser.add_argument("--watchdog-periods", type=int, default=20)
    parser.add_argument("--hum-mv", type=float, default=0.0, help="mains hum amplitude on the sEMG (mV)")
    parser.add_argument("--mains-hz", type=float, default=50.0)
    parser.add_argument("--connect", default=settings.zenoh_connect, help="Zenoh endpoints to connect to")
    parser.add_argument("--listen", default="", help="Zenoh endpoints to listen on (default none)")
    parser.add_argument("--mode", default=settings.zenoh_mode, choices=("peer", "client"))
    parser.add_argument("--duration-s", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--stats-json", default=None, metavar="PATH",
                        help="on exit, write the clock's lateness statistics and the process's CPU time as JSON")
    parser.add_argument("--log-level", default="INFO")
    return parser.parse_args(argv)


def options_from(args: argparse.Namespace) -> SimOptions:
    return SimOptions(patient=args.patient, schedule=args.schedule, load_kg=args.load_kg, seed=args.seed,
                      hum_mV=args.hum_mv, mains_hz=args.mains_hz, patient_params=dict(args.patient_params),
                      device_params=dict(args.device_params))


def write_stats(path: str, node: DeviceNode, stats, wall_s: float, cpu_s: float) -> None:
    """The run's numbers for benchmarks: clock statistics, wall and CPU time (s), command counters."""
    report = {"device_id": node.device_id, "kind": node.info.kind, "rate_hz": node.rate_hz,
              "physics_rate_hz": node.physics_rate_hz, "wall_s": wall_s, "cpu_s": cpu_s,
              "cpu_fraction": cpu_s / wall_s if wall_s > 0 else 0.0, **dataclasses.asdict(stats),
              "commands": {k: node.stats[k] for k in ("received", "applied", "ignored", "stale", "saturated")}}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=2)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(stream=sys.stderr, level=getattr(logging, args.log_level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    stop = threading.Event()

    def _stop(signum, _frame):
        stop.set()

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)

    spec = kind(args.kind)
    try:
        model = build_model(args.kind, options_from(args))
        node = DeviceNode(model, args.id, rate_hz=args.rate or spec.rate_hz,
                          physics_rate_hz=args.physics_rate or spec.physics_rate_hz,
                          watchdog_periods=args.watchdog_periods)
    except ValueError as exc:  # a bad option: say which, exit 2 like argparse
        log.error("cannot start %s device %s: %s", args.kind, args.id, exc)
        return 2
    node.listeners.append(lambda old, new, reason: log.info(
        "device %s status %s -> %s%s", node.device_id, old, new, f" ({reason})" if reason else ""))

    def _estop_button(signum, _frame):  # the simulated device's E-stop button: USR1 presses, USR2 releases
        model.estop_input = signum == signal.SIGUSR1

    signal.signal(signal.SIGUSR1, _estop_button)
    signal.signal(signal.SIGUSR2, _estop_button)

    from devices.node.runner import serve
    from devices.protocol.bus import open_session

    patient = (f" patient={args.patient} schedule={args.schedule} impairment={node.info.extra.get('impairment')}"
               f" load={args.load_kg:g} kg seed={args.seed}" if args.kind != "mock" else "")
    log.info("device %s started: kind=%s%s; rates control=%g Hz physics=%g Hz emg=%g Hz watchdog=%d periods; "
             "zenoh mode=%s connect=%s listen=%s", node.device_id, args.kind, patient, node.rate_hz,
             node.physics_rate_hz, node.info.emg_rate_hz, node.watchdog_periods, args.mode, args.connect or "-",
             args.listen or "-")
    session = _open_until_stopped(lambda: open_session(args.mode, args.listen, args.connect), stop)
    if session is None:  # asked to stop while still waiting for the bus (a client waits for its router)
        log.info("device %s stopped before the bus was reachable (%s %s)", node.device_id, args.mode, args.connect)
        return 0
    wall0, cpu0 = time.monotonic(), time.process_time()
    try:
        stats = serve(node, session, stop, duration_s=args.duration_s)
    finally:
        session.close()
    if args.stats_json:
        write_stats(args.stats_json, node, stats, wall_s=time.monotonic() - wall0, cpu_s=time.process_time() - cpu0)
    commands = {k: node.stats[k] for k in ("received", "applied", "ignored", "stale", "saturated")}
    log.info("device %s stopped: %s; commands %s dropped=%d %s", node.device_id, stats.line(),
             " ".join(f"{k}={v}" for k, v in commands.items()), node.drops.total, dict(node.drops.snapshot()))
    return 0
