"""The 3D view behind the backend's authentication.

viser has no authentication and listens on 127.0.0.1 only. The backend serves viser's page at
``/viewer/`` and proxies its WebSocket at ``/viewer/ws``; the WebSocket needs a viewer ticket (a short
JWT for one session, audience "viewer", so it cannot be used as an API token) that
``GET /api/v1/sessions/{id}/viewer`` hands out inside the iframe URL. The ticket also carries a random
viewer key, returned to that page alone: with it the page's replay slider addresses its own viewer
(``PUT /api/v1/sessions/{id}/viewer/replay``). The proxy passes the session, the key and the user to viser
in the upstream WebSocket's query (``backend.viewer.service``).
"""

from __future__ import annotations

import contextlib
import secrets
from datetime import UTC, datetime, timedelta
from pathlib import Path
from urllib.parse import quote, urlencode

import jwt
import viser
import websockets
from fastapi import APIRouter, Query, WebSocket, status
from fastapi.responses import FileResponse
from starlette.requests import HTTPConnection
from starlette.websockets import WebSocketDisconnect

from backend.auth.security import ALGORITHM
from backend.live.tasks import until_first_returns

VIEWER_PAGE = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
TICKET_AUDIENCE = "viewer"
TICKET_HOURS = 12

router = APIRouter(tags=["viewer"])


def new_viewer_key() -> str:
    return secrets.token_urlsafe(12)


def create_ticket(secret_key: str, user_id: int, session_id: int, viewer_key: str = "") -> str:
    now = datetime.now(UTC)
    claims = {"sub": str(user_id), "aud": TICKET_AUDIENCE, "session": str(session_id), "viewer": viewer_key,
              "iat": now, "exp": now + timedelta(hours=TICKET_HOURS)}
    return jwt.encode(claims, secret_key, algorithm=ALGORITHM)


def ticket_claims(secret_key: str, ticket: str) -> dict[str, str] | None:
    """The ticket's session, viewer key and user (``sub``), or None for an invalid or expired ticket."""
    try:
        claims = jwt.decode(ticket, secret_key, algorithms=[ALGORITHM], audience=TICKET_AUDIENCE,
                            options={"require": ["sub", "exp", "aud", "session"]})
    except jwt.InvalidTokenError:
        return None
    return {"session": str(claims["session"]), "viewer": str(claims.get("viewer", "")), "user": str(claims["sub"])}


def viewer_url(conn: HTTPConnection, ticket: str) -> str:
    """Same-origin iframe URL; viser's client takes its WebSocket address from ``?websocket=``."""
    scheme = "wss" if conn.url.scheme == "https" else "ws"
    socket = f"{scheme}://{conn.url.netloc}/viewer/ws?{urlencode({'ticket': ticket})}"
    return f"/viewer/?websocket={quote(socket, safe='')}"


@router.get("/viewer/", include_in_schema=False)
def viewer_page() -> FileResponse:
    return FileResponse(VIEWER_PAGE, media_type="text/html", headers={"Cache-Control": "no-cache"})


@router.websocket("/viewer/ws")
async def viewer_socket(websocket: WebSocket, ticket: str = Query("")) -> None:
    settings = websocket.app.state.settings
    claims = ticket_claims(settings.secret_key, ticket)
    service = getattr(websocket.app.state, "viewer", None)
    if claims is None or service is None:
        await websocket.close(code=status.WS_1008_POLICY_VIOLATION,
                              reason="invalid or expired viewer ticket; reload the session page")
        return
    offered = [p.strip() for p in websocket.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
    upstream_url = f"ws://127.0.0.1:{service.port}/?{urlencode(claims)}"
    try:
        upstream = await websockets.connect(upstream_url, subprotocols=offered or None, max_size=None,
                                            compression=None)
    except OSError:
        await websocket.close(code=status.WS_1011_INTERNAL_ERROR, reason="the 3D viewer is not running")
        return
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def browser_to_viewer() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            await upstream.send(message["bytes"] if message.get("bytes") is not None else message["text"])

    async def viewer_to_browser() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await websocket.send_bytes(data)
            else:
                await websocket.send_text(data)

    try:
        await until_first_returns(browser_to_viewer(), viewer_to_browser())
    finally:
        with contextlib.suppress(Exception, WebSocketDisconnect):
            await upstream.close()
        with contextlib.suppress(Exception):
            await websocket.close()
