"""``python -m controllers.runtime --device ID``: the control runtime for one device."""

from __future__ import annotations

import argparse
import json
import logging
import signal
import threading
import time

from backend.settings import Settings
from controllers.runtime.node import RuntimeNode
from devices.node import realtime
from devices.node.gcstats import GcPauses
from devices.protocol.bus import open_session


def write_stats(path: str, node: RuntimeNode, gc_pauses: GcPauses, wall_s: float, cpu_s: float) -> None:
    """The run's numbers for benchmarks (as a device node's ``--stats-json``): wall and CPU time (s) from the
    runtime's start, GC pauses from then on, and the device states the last session never received."""
    loop = node.loop
    report = {"device_id": node.device_id, "wall_s": wall_s, "cpu_s": cpu_s,
              "cpu_fraction": cpu_s / wall_s if wall_s > 0 else 0.0, "gc": gc_pauses.summary(),
              "state": node.state, "last_session": loop.session_id if loop else "",
              "states_missed": loop.states_missed if loop else 0, "dropped": node.drops.total}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=2)


def main(argv: list[str] | None = None) -> int:
    settings = Settings()
    parser = argparse.ArgumentParser(prog="python -m controllers.runtime", description=__doc__)
    parser.add_argument("--device", required=True, help="device id, e.g. pvsed-1")
    parser.add_argument("--connect", default=settings.zenoh_connect, help="Zenoh endpoint(s), comma-separated")
    parser.add_argument("--mode", default=settings.zenoh_mode, choices=["peer", "client"])
    parser.add_argument("--spool-dir", default=str(settings.spool_dir))
    parser.add_argument("--stats-json", default=None, metavar="PATH",
                        help="on exit, write the process's CPU time and GC pauses as JSON")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s runtime[%(name)s] %(levelname)s %(message)s")

    from pathlib import Path

    session = open_session(mode=args.mode, connect=args.connect)
    node = RuntimeNode(session, args.device, Path(args.spool_dir))
    node.start()  # collects and freezes the start-up heap
    gc_pauses = GcPauses().start()  # after that freeze: the start-up collection is not a loop pause
    wall0, cpu0 = time.monotonic(), time.process_time()
    realtime.apply_requested()  # after start-up: imports never run at real-time priority
    logging.getLogger("controllers.runtime").info("runtime for %s up, bus %s", args.device, args.connect)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    done.wait()
    node.close()
    gc_pauses.stop()
    if args.stats_json:
        write_stats(args.stats_json, node, gc_pauses, wall_s=time.monotonic() - wall0,
                    cpu_s=time.process_time() - cpu0)
    session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
