"""A deliberately non-conforming mock device for the suite's negative tests.

    python -m tests.devices.conformance.broken_device FLAW --id ID --connect ENDPOINT [--mode client|peer]

FLAW ``no_watchdog``: the node never trips its watchdog although its info promises 20 control periods.
FLAW ``skips_seqs``: every 25th state seq is skipped (its t stays on the tick count).
SIGTERM / SIGINT end it.
"""

from __future__ import annotations

import argparse
import signal
import threading

from devices.node import DeviceNode, MockDevice
from devices.node.runner import serve
from devices.protocol.bus import open_session


class SkippingNode(DeviceNode):
    def tick(self) -> None:
        super().tick()
        if self._seq % 25 == 0:  # the state seq to publish next; skipping it leaves a gap in the stream
            self._seq += 1


def build(flaw: str, device_id: str) -> DeviceNode:
    if flaw == "no_watchdog":
        node = DeviceNode(MockDevice(), device_id, watchdog_periods=20)
        node.watchdog_periods = 10**9  # the info (built above) still says 20
        return node
    if flaw == "skips_seqs":
        return SkippingNode(MockDevice(), device_id)
    raise ValueError(f"unknown flaw {flaw!r}")


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("flaw", choices=("no_watchdog", "skips_seqs"))
    parser.add_argument("--id", required=True)
    parser.add_argument("--connect", required=True)
    parser.add_argument("--mode", default="client")
    args = parser.parse_args()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    node = build(args.flaw, args.id)
    session = open_session(args.mode, connect=args.connect)
    try:
        serve(node, session, stop)
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
