"""Start-up of the backend's live side: bus bridge, recorder, live hub and 3D viewer, and their shutdown."""

from __future__ import annotations

import asyncio
import functools
import logging
import threading

import zenoh
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from backend.bus.bridge import BusBridge
from backend.calibrations import store as calibrations
from backend.live.hub import LiveHub
from backend.recorder.recorder import Recorder
from backend.settings import Settings
from backend.viewer.service import ViewerService

log = logging.getLogger("backend.bus")

RECONCILE_AFTER_S = 2.0


def _device_model(bridge: BusBridge, device_id: str) -> dict | None:
    """A device's ``info.model`` (its arm's link lengths, …) for the 3D view, None when it does not answer."""
    info = bridge.device_info(device_id, timeout=1.0)
    return dict(info.model) if info is not None else None


@asynccontextmanager
async def bus_lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: Settings = app.state.settings
    if not settings.bus_enabled:
        yield
        return
    hub = LiveHub()
    hub.bind(asyncio.get_running_loop())
    # The backend is a client of the bus router (the launcher's `devices.protocol.router`, or a Zenoh
    # router in a deployment); it does not route itself, so device ↔ runtime traffic never waits on it.
    try:
        bridge = await asyncio.to_thread(BusBridge, "", settings.zenoh_connect, "client")
    except zenoh.ZError as exc:
        raise RuntimeError(f"no Zenoh router answers at {settings.zenoh_connect}: start one "
                           f"(`python -m devices.protocol.router`, or `make run`) — {exc}") from None
    recorder = Recorder(app.state.sessionmaker, fetch_spool=bridge.fetch_spool, on_session_ended=hub.publish_status,
                        runtime_status=bridge.runtime_status)
    recorder.start()
    # sessions the database calls live (the backend restarted mid-session): once liveliness has settled,
    # fill their gaps from the runtimes' spools and close those that ended meanwhile
    reconcile = threading.Timer(RECONCILE_AFTER_S, recorder.submit_reconcile)
    reconcile.daemon = True
    reconcile.start()
    viewer = (ViewerService(settings.viewer_port, app.state.sessionmaker, functools.partial(_device_model, bridge))
              if settings.viewer_enabled else None)
    bridge.add_telemetry_sink(recorder.submit_batch)
    bridge.add_telemetry_sink(hub.publish_batch)
    bridge.add_event_sink(recorder.submit_event)
    bridge.add_event_sink(hub.publish_event)
    bridge.add_event_sink(functools.partial(calibrations.on_event, app.state.sessionmaker))
    bridge.add_runtime_lost_sink(recorder.submit_runtime_lost)
    bridge.add_runtime_found_sink(recorder.submit_runtime_found)
    if viewer is not None:
        bridge.add_telemetry_sink(viewer.on_batch)
    app.state.bus, app.state.recorder, app.state.live, app.state.viewer = bridge, recorder, hub, viewer
    log.info("bus connected to %s%s", settings.zenoh_connect,
             f", 3D viewer on 127.0.0.1:{viewer.port}" if viewer else "")
    try:
        yield
    finally:
        reconcile.cancel()
        await asyncio.to_thread(bridge.close)
        await asyncio.to_thread(recorder.close)
        if viewer is not None:
            viewer.close()
