"""Opening a Zenoh session for the rehab bus: endpoints from configuration, scouting always off.

Every process (backend, runtime, device node, tools) opens its session through ``open_session`` so the
transport settings (lease, scouting, timeouts) are the same everywhere.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import zenoh


def zenoh_config(
    mode: str = "peer",
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    connect_timeout_ms: int | None = None,
    lease_ms: int = 3000,
) -> zenoh.Config:
    """Build a Zenoh config. ``lease_ms`` bounds how long a hung peer's liveliness survives."""
    config: dict = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {"link": {"tx": {"lease": lease_ms, "keep_alive": 4}}},
    }
    if listen:
        config["listen"] = {"endpoints": list(listen)}
    if connect:
        config["connect"] = {"endpoints": list(connect)}
        if connect_timeout_ms is not None:
            config["connect"]["timeout_ms"] = connect_timeout_ms
    return zenoh.Config.from_json5(json.dumps(config))


def publisher_qos(stream: str) -> dict:
    """Publisher options of a control-loop stream (``declare_publisher(key, **publisher_qos(stream))``), defined
    once so the device, the runtime and the benchmarks that mimic them agree. ``state`` (and the healthy arm's
    ``reference``) and ``command``: no batching (express), dropped rather than queued under congestion (the
    newest is what matters; the device holds the last command and its watchdog counts what is missing), the
    command at the highest priority; ``emg``: express at ordinary data priority."""
    drop = zenoh.CongestionControl.DROP
    options = {
        "state": dict(congestion_control=drop, priority=zenoh.Priority.DATA_HIGH, express=True),
        "command": dict(congestion_control=drop, priority=zenoh.Priority.REAL_TIME, express=True),
        "emg": dict(congestion_control=drop, priority=zenoh.Priority.DATA, express=True),
    }
    return options[stream]


def split_endpoints(value: str | Sequence[str]) -> list[str]:
    """``"tcp/a:1,tcp/b:2"`` → ``["tcp/a:1", "tcp/b:2"]``; empty entries dropped."""
    if isinstance(value, str):
        return [part.strip() for part in value.split(",") if part.strip()]
    return [part for part in value if part]


def open_session(
    mode: str = "peer",
    listen: str | Sequence[str] = (),
    connect: str | Sequence[str] = (),
    connect_timeout_ms: int | None = -1,
) -> zenoh.Session:
    """Open a session; a peer that connects keeps retrying in the background until the other side is up."""
    return zenoh.open(
        zenoh_config(mode, split_endpoints(listen), split_endpoints(connect), connect_timeout_ms)
    )
