"""Zenoh key expressions of the bus contract, protocol version 1.

Every process builds its keys here; nothing else spells a key by hand. The prefix carries the protocol
version, so a v2 bus can run beside v1 without either side decoding the other's messages.
"""

from __future__ import annotations

import functools
import re

PREFIX = "rehab/v1"

ID_PATTERN = r"^[A-Za-z0-9_\-.]{1,64}$"  # device and session ids (one key chunk); REST schemas use it too
_ID = re.compile(ID_PATTERN)


def check_id(identifier: str) -> str:
    """Return ``identifier`` if it is a valid device or session id (no '/', '*', '$', '?', '#')."""
    if not isinstance(identifier, str) or not _ID.match(identifier):
        raise ValueError(f"invalid id {identifier!r}: use 1-64 letters, digits, '_', '-' or '.'")
    return identifier


def device_info(device: str) -> str:
    return f"{PREFIX}/device/{check_id(device)}/info"


def device_state(device: str) -> str:
    return f"{PREFIX}/device/{check_id(device)}/state"


def device_emg(device: str) -> str:
    return f"{PREFIX}/device/{check_id(device)}/emg"


def device_reference(device: str) -> str:
    return f"{PREFIX}/device/{check_id(device)}/reference"


def device_command(device: str) -> str:
    return f"{PREFIX}/device/{check_id(device)}/command"


def device_control(device: str) -> str:
    """Lifecycle queries to a device node (activate, deactivate, reset, estop)."""
    return f"{PREFIX}/device/{check_id(device)}/control"


def device_alive(device: str) -> str:
    return f"{PREFIX}/device/{check_id(device)}/alive"


def runtime_control(device: str) -> str:
    return f"{PREFIX}/runtime/{check_id(device)}/control"


def runtime_alive(device: str) -> str:
    return f"{PREFIX}/runtime/{check_id(device)}/alive"


def session_telemetry(session: str) -> str:
    return f"{PREFIX}/session/{check_id(session)}/telemetry"


def session_events(session: str) -> str:
    return f"{PREFIX}/session/{check_id(session)}/events"


def session_spool(session: str) -> str:
    return f"{PREFIX}/session/{check_id(session)}/spool"


def backend_alive(instance: str) -> str:
    """Liveliness token of a backend instance: runtimes follow it for the backend-loss policy."""
    return f"{PREFIX}/backend/{check_id(instance)}/alive"


# Wildcards for subscribers that follow every device or session.
ALL_DEVICES_ALIVE = f"{PREFIX}/device/*/alive"
ALL_RUNTIMES_ALIVE = f"{PREFIX}/runtime/*/alive"
ALL_BACKENDS_ALIVE = f"{PREFIX}/backend/*/alive"
ALL_SESSION_TELEMETRY = f"{PREFIX}/session/*/telemetry"
ALL_SESSION_EVENTS = f"{PREFIX}/session/*/events"
ALL_SESSION_SPOOLS = f"{PREFIX}/session/*/spool"

_KEY = re.compile(r"^rehab/v(?P<version>\d+)/(?P<scope>device|runtime|session|backend)/(?P<id>[^/]+)/(?P<topic>[a-z_]+)$")


@functools.lru_cache(maxsize=4096)  # a process sees few keys, each on every message: parse each once
def _parse(key: str) -> tuple[str, str, str]:
    match = _KEY.match(key)
    if not match:
        raise ValueError(f"not a rehab bus key: {key!r}")
    if match["version"] != PREFIX.split("/v")[1]:
        raise ValueError(f"key {key!r} is protocol v{match['version']}, this node speaks {PREFIX}")
    return match["scope"], match["id"], match["topic"]


def parse(key: str) -> tuple[str, str, str]:
    """Split a concrete key into ``(scope, id, topic)``; raise ValueError for a foreign key.

    >>> parse("rehab/v1/device/pvsed-1/state")
    ('device', 'pvsed-1', 'state')
    """
    return _parse(str(key))
