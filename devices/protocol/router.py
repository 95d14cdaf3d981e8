"""``python -m devices.protocol.router``: a Zenoh router for the rehab bus, in its own process.

Device nodes, runtimes and the backend open client sessions and connect here. In the embedded default
(`make run`) the launcher starts this router with real-time priority, so that routing every state and
command between a device and its runtime never waits behind the web application or a browser; a
deployment can use the official Zenoh router instead (docker-compose.yml).
"""

from __future__ import annotations

import argparse
import logging
import signal
import threading

from devices.node import realtime
from devices.protocol.bus import open_session, split_endpoints


def main(argv: list[str] | None = None) -> int:
    from backend.settings import Settings

    settings = Settings()
    parser = argparse.ArgumentParser(prog="python -m devices.protocol.router", description=__doc__)
    parser.add_argument("--listen", default=settings.zenoh_listen, help="endpoint(s) to listen on, comma-separated")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s router %(levelname)s %(message)s")
    if not split_endpoints(args.listen):
        parser.error("give at least one endpoint to listen on (REHAB_ZENOH_LISTEN or --listen)")
    session = open_session(mode="router", listen=args.listen)
    realtime.apply_requested()
    logging.info("rehab bus router listening on %s", args.listen)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    done.wait()
    session.close()
    logging.info("router stopped")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
