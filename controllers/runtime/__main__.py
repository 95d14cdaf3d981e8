"""``python -m controllers.runtime --device ID``: the control runtime for one device."""

from __future__ import annotations

import argparse
import logging
import signal
import threading

from backend.settings import Settings
from controllers.runtime.node import RuntimeNode
from devices.node import realtime
from devices.protocol.bus import open_session


def main(argv: list[str] | None = None) -> int:
    settings = Settings()
    parser = argparse.ArgumentParser(prog="python -m controllers.runtime", description=__doc__)
    parser.add_argument("--device", required=True, help="device id, e.g. pvsed-1")
    parser.add_argument("--connect", default=settings.zenoh_connect, help="Zenoh endpoint(s), comma-separated")
    parser.add_argument("--mode", default=settings.zenoh_mode, choices=["peer", "client"])
    parser.add_argument("--spool-dir", default=str(settings.spool_dir))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s runtime[%(name)s] %(levelname)s %(message)s")

    from pathlib import Path

    session = open_session(mode=args.mode, connect=args.connect)
    node = RuntimeNode(session, args.device, Path(args.spool_dir))
    node.start()
    realtime.apply_requested()  # after start-up: imports never run at real-time priority
    logging.getLogger("controllers.runtime").info("runtime for %s up, bus %s", args.device, args.connect)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    done.wait()
    node.close()
    session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
