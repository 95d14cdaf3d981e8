"""The client address of the request being served, for the audit log: an ASGI middleware puts it in a
context variable that ``backend.audit.service.record`` reads, so no route has to pass it along. Work the bus
does (the recorder, reconciling at start-up) runs outside any request and is recorded with no address."""

from __future__ import annotations

from contextvars import ContextVar

from starlette.types import ASGIApp, Receive, Scope, Send

client_address: ContextVar[str | None] = ContextVar("audit_client_address", default=None)


class ClientAddressMiddleware:
    """Sets ``client_address`` for each HTTP request and WebSocket (the peer uvicorn reports; behind a proxy,
    run uvicorn with ``--proxy-headers`` so it is the forwarded client)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        client = scope.get("client")
        token = client_address.set(client[0] if client else None)
        try:
            await self.app(scope, receive, send)
        finally:
            client_address.reset(token)
