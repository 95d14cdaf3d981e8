"""Running the two directions of a socket (or any coroutines) until the first one ends; relaying a bus
session's live messages (``LiveHub``) to one WebSocket."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Coroutine
from typing import Any

from fastapi import WebSocket
from sqlalchemy.orm import Session
from starlette.websockets import WebSocketDisconnect

from backend.auth.service import AuthError, user_from_token


async def until_first_returns(*coroutines: Coroutine[Any, Any, Any]) -> None:
    """Run the coroutines concurrently; when one returns or raises, cancel the others and wait for them."""
    tasks = [asyncio.create_task(coroutine) for coroutine in coroutines]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)


async def signed_in(websocket: WebSocket, db: Session, token: str) -> bool:
    """True for a valid access token; otherwise the handshake is closed with 4401 and the reason."""
    try:
        user_from_token(db, token)
    except AuthError as exc:
        await websocket.close(code=4401, reason=exc.detail)
        return False
    return True


async def relay(websocket: WebSocket, hub, bus_id: str, first: dict[str, Any],
                max_rate_hz: float | None = None) -> None:
    """Accept ``websocket``, send ``first``, then every hub message of ``bus_id`` until the browser leaves
    (telemetry decimated to ``max_rate_hz`` samples per second when given)."""
    await websocket.accept()
    queue = hub.subscribe(bus_id, max_rate_hz)
    try:
        await websocket.send_json(first)

        async def forward() -> None:
            while True:
                await websocket.send_text((await queue.get()).decode())

        async def drain() -> None:  # notices the browser leaving
            while (await websocket.receive())["type"] != "websocket.disconnect":
                pass

        await until_first_returns(forward(), drain())
    except WebSocketDisconnect:
        pass
    finally:
        hub.unsubscribe(bus_id, queue)
        with contextlib.suppress(Exception):
            await websocket.close()
