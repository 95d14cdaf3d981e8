"""``python -m devices.conformance DEVICE_ID``: run the device conformance suite over the bus.

    python -m devices.conformance DEVICE_ID [--connect ENDPOINTS] [--listen ENDPOINTS] [--mode peer|client]
        [--json PATH] [--only CHECK,...] [--wait-s 10] [--stream-s 2] [--joint-limit-tol RAD] [--strict]
        [--quiet]

Endpoints and mode default to ``backend.settings.Settings()`` (REHAB_ZENOH_CONNECT, REHAB_ZENOH_MODE)
unless ``--connect`` / ``--listen`` / ``--mode`` are given. Prints one line per check (PASS/FAIL, or WARN
for a failed advisory check, and why); exit code 0 when every required check passed (``--strict``: every
check), 1 when one failed, 2 when the bus could not be opened or the arguments are wrong.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

from devices.conformance.context import Config, Context
from devices.conformance.probe import Probe
from devices.conformance.result import conforms, report, table, write_report
from devices.conformance.suite import CHECKS, run_suite


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m devices.conformance",
                                     description="Check a device node against the bus contract.")
    parser.add_argument("device_id", help="device id on the bus, e.g. pvsed-1")
    parser.add_argument("--connect", default=None, help="Zenoh endpoints to connect to (default REHAB_ZENOH_CONNECT)")
    parser.add_argument("--listen", default=None, help="Zenoh endpoints to listen on")
    parser.add_argument("--mode", default=None, choices=("peer", "client"), help="default REHAB_ZENOH_MODE")
    parser.add_argument("--json", dest="json_path", default=None, metavar="PATH", help="write a JSON report")
    parser.add_argument("--only", default="", help=f"comma-separated checks ({', '.join(CHECKS)})")
    defaults = Config()
    parser.add_argument("--wait-s", type=float, default=defaults.wait_s, help="how long to wait for the device, s")
    parser.add_argument("--stream-s", type=float, default=defaults.stream_s, help="stream recording window, s")
    parser.add_argument("--joint-limit-tol", type=float, default=defaults.joint_limit_tol, metavar="RAD",
                        help="joint angles may read this far beyond the info limits (rad, default 1°)")
    parser.add_argument("--strict", action="store_true", help="advisory checks (WARN) fail the run too")
    parser.add_argument("--quiet", action="store_true", help="print only the table at the end")
    return parser.parse_args(argv)


def endpoints(args: argparse.Namespace) -> tuple[str, str, str]:
    """(mode, connect, listen): the command line where given, else the settings."""
    from backend.settings import Settings

    settings = Settings()
    mode = args.mode or settings.zenoh_mode
    if args.connect is None and args.listen is None:
        return mode, settings.zenoh_connect, ""
    return mode, args.connect or "", args.listen or ""


def open_bus(mode: str, connect: str, listen: str, timeout_s: float):
    """Open the session, giving up after ``timeout_s`` (a client waits for its router otherwise)."""
    from devices.protocol.bus import open_session

    box: dict = {}

    def run() -> None:
        try:
            box["session"] = open_session(mode, listen, connect, connect_timeout_ms=int(timeout_s * 1000))
        except Exception as exc:
            box["error"] = exc

    thread = threading.Thread(target=run, name="zenoh-open", daemon=True)
    thread.start()
    thread.join(timeout_s + 2.0)
    if "session" in box:
        return box["session"], ""
    return None, str(box.get("error", f"no bus within {timeout_s:g} s"))


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    only = [name.strip() for name in args.only.split(",") if name.strip()]
    unknown = sorted(set(only) - set(CHECKS))
    if unknown:
        print(f"unknown check(s) {', '.join(unknown)}; known: {', '.join(CHECKS)}", file=sys.stderr)
        return 2
    config = Config(wait_s=args.wait_s, stream_s=args.stream_s, joint_limit_tol=args.joint_limit_tol)
    mode, connect, listen = endpoints(args)
    session, problem = open_bus(mode, connect, listen, args.wait_s)
    if session is None:
        print(f"cannot open the bus (mode={mode} connect={connect or '-'} listen={listen or '-'}): {problem}",
              file=sys.stderr)
        return 2
    started = time.time()
    t0 = time.perf_counter()
    probe = Probe(session, args.device_id, reply_timeout_s=config.reply_timeout_s)
    try:
        def show(result) -> None:
            if not args.quiet:
                print(f"{result.verdict} {result.name} ({result.duration_s:.2f} s): "
                      f"{result.detail}", flush=True)

        results = run_suite(Context(probe, config), only or None, on_result=show)
    except KeyboardInterrupt:  # leave the device as found: reset, and the responder silent
        probe.respond(False)
        probe.control("reset")
        print("interrupted; device reset", file=sys.stderr)
        return 130
    finally:
        probe.close()
        session.close()
    duration = time.perf_counter() - t0
    print()
    print(table(results))
    ok = conforms(results, args.strict)
    print(f"device {args.device_id}: {'CONFORMS' if ok else 'DOES NOT CONFORM'} ({duration:.1f} s)")
    if args.json_path:
        write_report(args.json_path, report(args.device_id, results, args.strict, started_unix_s=started,
                                            duration_s=duration,
                                            mode=mode, connect=connect, listen=listen,
                                            config=config.__dict__))
    return 0 if ok else 1
