"""Real-time scheduling of the control-loop processes (device nodes, runtimes, the bus router).

The device clock, the control loop and the bus router between them keep a 40 ms watchdog: on a busy machine
they must not wait behind the backend or a browser, so they run under SCHED_FIFO as control loops do (all
sleep between ticks; the kernel's real-time throttling keeps a share for everything else).

The launcher asks for it through the environment (``REHAB_REALTIME``: ``pinned`` = on the last CPU only,
``spread`` = on every CPU); each process applies it itself once it is started — after its imports and its
bus session are up — so that a process that starts or restarts (seconds of CPU-bound imports) never runs
them at real-time priority, where they would delay the loops of the devices already running. It then
applies to every thread the process has (the Zenoh threads that deliver commands included); threads
started later inherit it.

SCHED_FIFO needs root or CAP_SYS_NICE; otherwise a lower niceness, otherwise nothing.
"""

from __future__ import annotations

import logging
import os

ENV = "REHAB_REALTIME"
PRIORITY = 10  # SCHED_FIFO, low among real-time priorities (kernel threads use 50 and up)
NICE = -10  # where real-time scheduling is not allowed

log = logging.getLogger("devices.node.realtime")


def _threads() -> list[int]:
    try:
        return [int(tid) for tid in os.listdir("/proc/self/task")]
    except OSError:  # not Linux: the calling thread only
        return [0]


def realtime_priority(pinned: bool = False) -> str:
    """SCHED_FIFO (or a lower niceness) for every thread of this process; ``pinned``: on the last CPU only,
    so that the web side and a local browser keep the others. Returns what was applied."""
    cpus = sorted(os.sched_getaffinity(0))
    applied = "unchanged"
    for tid in _threads():
        try:
            if pinned and len(cpus) > 1:
                os.sched_setaffinity(tid, cpus[-1:])
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(PRIORITY))
            applied = f"SCHED_FIFO {PRIORITY}" + (f" on CPU {cpus[-1]}" if pinned and len(cpus) > 1 else "")
        except (OSError, AttributeError):
            try:
                os.setpriority(os.PRIO_PROCESS, tid, NICE)
                applied = f"nice {NICE}"
            except OSError:
                pass
    return applied


def apply_requested() -> str:
    """Apply what ``REHAB_REALTIME`` asks for (nothing when unset); log and return what was applied."""
    request = os.environ.get(ENV, "")
    if request not in ("pinned", "spread"):
        return "unchanged"
    applied = realtime_priority(pinned=request == "pinned")
    log.info("scheduling: %s (%s requested)", applied, request)
    return applied
