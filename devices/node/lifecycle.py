"""The device lifecycle as a pure transition table (statuses: devices.protocol.messages.DeviceStatus).

    inactive ──activate──▶ active ──deactivate──▶ inactive
       ▲                     │ watchdog / protective_stop op / Command.protective_stop / fault
       │ reset               ▼
       └──────────── protective_stop (latched)        any ──estop──▶ estop (latched) ──reset──▶ inactive

- ``configure`` (the device's options) is accepted only while inactive.
- ``activate`` is refused while a stop is latched ("... send reset first").
- ``deactivate`` never clears a latch: it answers ok (the device is compliant either way) and the reply's
  status tells the truth.
- ``reset`` from any status goes to inactive (from active it is a deactivate).
- ``protective_stop`` while in estop keeps estop (the stronger stop); ``estop`` always wins.
"""

from __future__ import annotations

from typing import NamedTuple

LATCHED = ("protective_stop", "estop")
OPS = ("configure", "activate", "deactivate", "reset", "estop", "protective_stop")


class Transition(NamedTuple):
    status: str  # the status after the op
    ok: bool
    error: str = ""


def _latched_error(status: str) -> str:
    return "device is in protective stop; send reset first" if status == "protective_stop" \
        else "device is in estop; send reset first"


def transition(status: str, op: str) -> Transition:
    """Where ``op`` takes a device in ``status``; ``ok`` False with the reason when it is refused."""
    if op == "configure":
        if status == "inactive":
            return Transition("inactive", True)
        hint = "send reset first" if status in LATCHED else "deactivate first"
        return Transition(status, False, f"configure is accepted only while inactive (device is {status}); {hint}")
    if op == "activate":
        if status in LATCHED:
            return Transition(status, False, _latched_error(status))
        return Transition("active", True)
    if op == "deactivate":
        if status in LATCHED:
            return Transition(status, True)
        return Transition("inactive", True)
    if op == "reset":
        return Transition("inactive", True)
    if op == "estop":
        return Transition("estop", True)
    if op == "protective_stop":
        return Transition("estop" if status == "estop" else "protective_stop", True)
    return Transition(status, False, f"unknown op {op!r}; expected one of {', '.join(OPS)}")
