"""Start-up of the backend's live side: bus bridge, recorder, live hub and 3D viewer, and their shutdown."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from backend.bus.bridge import BusBridge
from backend.live.hub import LiveHub
from backend.recorder.recorder import Recorder
from backend.settings import Settings
from backend.viewer.service import ViewerService

log = logging.getLogger("backend.bus")


@asynccontextmanager
async def bus_lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: Settings = app.state.settings
    if not settings.bus_enabled:
        yield
        return
    hub = LiveHub()
    hub.bind(asyncio.get_running_loop())
    # Embedded default: the backend listens and everyone connects to it. Behind a router (compose), the
    # backend connects to the router like the other processes.
    connect = "" if settings.zenoh_connect == settings.zenoh_listen else settings.zenoh_connect
    mode = "router" if settings.zenoh_listen else settings.zenoh_mode
    bridge = await asyncio.to_thread(BusBridge, settings.zenoh_listen, connect, mode)
    recorder = Recorder(app.state.sessionmaker, fetch_spool=bridge.fetch_spool, on_session_ended=hub.publish_status)
    recorder.start()
    viewer = ViewerService(settings.viewer_port) if settings.viewer_enabled else None
    bridge.add_telemetry_sink(recorder.submit_batch)
    bridge.add_telemetry_sink(hub.publish_batch)
    bridge.add_event_sink(recorder.submit_event)
    bridge.add_event_sink(hub.publish_event)
    bridge.add_runtime_lost_sink(recorder.submit_runtime_lost)
    if viewer is not None:
        bridge.add_telemetry_sink(viewer.on_batch)
    app.state.bus, app.state.recorder, app.state.live, app.state.viewer = bridge, recorder, hub, viewer
    log.info("bus listening on %s%s", settings.zenoh_listen,
             f", 3D viewer on 127.0.0.1:{viewer.port}" if viewer else "")
    try:
        yield
    finally:
        await asyncio.to_thread(bridge.close)
        await asyncio.to_thread(recorder.close)
        if viewer is not None:
            viewer.close()
