"""Serving a device node on a Zenoh session in real time until asked to stop.

``serve`` declares the node's bus entities, freezes the start-up heap (``gc.freeze()``: the collector then
never rescans the long-lived objects, which keeps its pauses short), starts the optional GC-pause recorder
(``devices.node.gcstats``) after that freeze, paces ``node.tick()`` with the
:class:`RealTimeClock` and undeclares everything on the way out. Signals are installed by the caller
(the CLI): they only set the stop event, the loop ends within one control period.
"""

from __future__ import annotations

import gc
import logging
import threading

import zenoh

from devices.node import realtime
from devices.node.clock import ClockStats, RealTimeClock
from devices.node.gcstats import GcPauses
from devices.node.node import DeviceNode
from devices.node.transport import ZenohTransport

log = logging.getLogger("devices.node")


def serve(node: DeviceNode, session: zenoh.Session, stop: threading.Event,
          duration_s: float | None = None, gc_pauses: GcPauses | None = None) -> ClockStats:
    """Run ``node`` in real time on ``session`` until ``stop`` is set (or ``duration_s`` device seconds)."""
    transport = ZenohTransport(session, node)
    # Catching up after a stall runs ticks back to back, when no runtime can answer them: a burst of
    # watchdog_periods would trip the watchdog by itself. Beyond a quarter of it the clock re-anchors instead
    # (device time then lags wall time by the stall; the clock counts an overrun).
    clock = RealTimeClock(node.control_period,
                          max_behind_s=max(1, node.watchdog_periods // 4) * node.control_period)
    max_ticks = None if duration_s is None else int(round(duration_s * node.rate_hz))
    node.serving = True
    realtime.apply_requested()  # now, not at exec: the imports and the session opening ran at normal priority
    try:
        gc.collect()
        gc.freeze()
        if gc_pauses is not None:
            gc_pauses.start()
        clock.start()
        while not stop.is_set():
            node.tick()
            if max_ticks is not None and clock.ticks + 1 >= max_ticks:
                break
            clock.wait()
    finally:
        node.serving = False
        if gc_pauses is not None:
            gc_pauses.stop()
        transport.close()
        gc.unfreeze()
    stats = clock.stats()
    if transport.errors:
        log.warning("device %s: callback errors %s", node.device_id, dict(transport.errors))
    return stats
