"""``python -m devices.sim``: run a simulated device node on the bus.

    python -m devices.sim --device pvsed-1 --kind pvsed --patient moderate [--load-kg 0]
        [--connect tcp/127.0.0.1:7447] [--listen ENDPOINTS] [--mode peer|client] [--seed N]
        [--rate-hz 500] [--physics-rate-hz 1000] [--watchdog-periods 20] [--imu-rate-hz 200]
        [--hum-mv 0] [--mains-hz 50] [--duration-s S] [--log-level INFO]

Defaults come from ``backend.settings.Settings()`` (REHAB_ZENOH_CONNECT, REHAB_ZENOH_MODE, first of
REHAB_DEVICE_IDS). Logs to stderr: one line on start, one per status change, one on exit (clock and
command statistics). SIGTERM / SIGINT end the loop, undeclare, close the session and exit 0.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

from devices.node.mock import MockDevice
from devices.node.model import DeviceModel
from devices.node.node import DeviceNode

log = logging.getLogger("devices.sim")

KINDS = ("pvsed", "mock")


def build_model(kind: str, patient: str = "moderate", load_kg: float = 0.0, seed: int | None = 0,
                imu_rate_hz: float = 200.0, hum_mv: float = 0.0, mains_hz: float = 50.0) -> DeviceModel:
    """The device model of ``kind`` ("pvsed" or "mock")."""
    if kind == "pvsed":
        from devices.sim.pvsed.device import PvsedDevice

        return PvsedDevice.from_profile(patient, load_kg, seed=seed, imu_rate_hz=imu_rate_hz, hum_mV=hum_mv,
                                        mains_hz=mains_hz)
    if kind == "mock":
        return MockDevice()
    raise ValueError(f"unknown device kind {kind!r}; choose one of {', '.join(KINDS)}")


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


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from backend.settings import Settings
    from devices.sim.pvsed.profiles import PROFILES

    settings = Settings()
    default_device = next((d.strip() for d in settings.device_ids.split(",") if d.strip()), "pvsed-1")
    parser = argparse.ArgumentParser(prog="python -m devices.sim", description="Run a simulated device node.")
    parser.add_argument("--device", default=default_device, help="device id (default: first of REHAB_DEVICE_IDS)")
    parser.add_argument("--kind", default="pvsed", choices=KINDS)
    parser.add_argument("--patient", default="moderate", choices=sorted(PROFILES), help="virtual patient profile")
    parser.add_argument("--load-kg", type=float, default=0.0, help="dumbbell in the healthy hand (kg)")
    parser.add_argument("--connect", default=settings.zenoh_connect, help="Zenoh endpoints to connect to")
    parser.add_argument("--listen", default="", help="Zenoh endpoints to listen on (default none)")
    parser.add_argument("--mode", default=settings.zenoh_mode, choices=("peer", "client"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rate-hz", type=float, default=500.0, help="control / state rate")
    parser.add_argument("--physics-rate-hz", type=float, default=1000.0)
    parser.add_argument("--watchdog-periods", type=int, default=20)
    parser.add_argument("--imu-rate-hz", type=float, default=200.0)
    parser.add_argument("--hum-mv", type=float, default=0.0, help="mains hum amplitude on the sEMG (mV)")
    parser.add_argument("--mains-hz", type=float, default=50.0)
    parser.add_argument("--duration-s", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--log-level", default="INFO")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(stream=sys.stderr, level=getattr(logging, args.log_level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    stop = threading.Event()

    def _stop(signum, _frame):
        stop.set()

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)

    model = build_model(args.kind, args.patient, args.load_kg, args.seed, args.imu_rate_hz, args.hum_mv,
                        args.mains_hz)
    node = DeviceNode(model, args.device, rate_hz=args.rate_hz, physics_rate_hz=args.physics_rate_hz,
                      watchdog_periods=args.watchdog_periods)
    node.listeners.append(lambda old, new, reason: log.info(
        "device %s status %s -> %s%s", node.device_id, old, new, f" ({reason})" if reason else ""))

    from devices.node.runner import serve
    from devices.protocol.bus import open_session

    patient = (f" patient={args.patient} impairment={node.info.extra.get('impairment')} load={args.load_kg:g} kg"
               if args.kind == "pvsed" else "")
    log.info("device %s started: kind=%s%s; rates control=%g Hz physics=%g Hz emg=%g Hz watchdog=%d periods; "
             "zenoh mode=%s connect=%s listen=%s", node.device_id, args.kind, patient, node.rate_hz,
             node.physics_rate_hz, node.info.emg_rate_hz, node.watchdog_periods, args.mode, args.connect or "-",
             args.listen or "-")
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
