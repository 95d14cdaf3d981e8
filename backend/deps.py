"""Typed FastAPI dependencies shared by every router.

    from backend.deps import DbSession, CurrentUser, SettingsDep, require_roles

    @router.post("/things")
    def create(db: DbSession, user: Annotated[User, Depends(require_roles("admin", "clinician"))]): ...

``get_db`` and ``get_app_settings`` take an ``HTTPConnection``, so they work in WebSocket endpoints too;
``WebSocketUser`` authenticates a WebSocket from its ``?token=`` query parameter.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Query, WebSocketException, status
from fastapi.security import OAuth2PasswordBearer
from sqlalchemy.orm import Session
from starlette.requests import HTTPConnection

from backend.auth.service import AuthError, user_from_token
from backend.db import ROLES, User
from backend.settings import Settings

oauth2_scheme = OAuth2PasswordBearer(tokenUrl="/api/v1/auth/login", auto_error=False)


def get_app_settings(conn: HTTPConnection) -> Settings:
    return conn.app.state.settings


def get_db(conn: HTTPConnection) -> Iterator[Session]:
    """One session per request, closed (and rolled back if uncommitted) afterwards. Services commit."""
    with conn.app.state.sessionmaker() as session:
        yield session


SettingsDep = Annotated[Settings, Depends(get_app_settings)]
DbSession = Annotated[Session, Depends(get_db)]


def get_current_user(db: DbSession, token: Annotated[str | None, Depends(oauth2_scheme)]) -> User:
    try:
        return user_from_token(db, token)
    except AuthError as exc:
        headers = {"WWW-Authenticate": "Bearer"} if exc.status_code == 401 else None
        raise HTTPException(exc.status_code, exc.detail, headers=headers) from None


CurrentUser = Annotated[User, Depends(get_current_user)]


def require_roles(*roles: str) -> Callable[[User], User]:
    """A dependency that returns the current user if their role is one of ``roles``, else answers 403."""
    unknown = set(roles) - set(ROLES)
    if not roles or unknown:
        raise ValueError(f"require_roles needs roles among {ROLES}, got {roles}")

    def _check(user: CurrentUser) -> User:
        if user.role not in roles:
            raise HTTPException(status.HTTP_403_FORBIDDEN, f"Your role ({user.role}) may not do this")
        return user

    _check.__name__ = f"require_{'_or_'.join(roles)}"
    _check.roles = roles  # read by backend.permissions (the documented matrix)
    return _check


AdminUser = Annotated[User, Depends(require_roles("admin"))]
ClinicianUser = Annotated[User, Depends(require_roles("admin", "clinician"))]  # may edit clinical records


def get_websocket_user(conn: HTTPConnection, token: Annotated[str | None, Query()] = None) -> User:
    """For WebSocket endpoints (``/…?token=<access token>``): the user, or the handshake is refused (1008).

    Uses a short session of its own (a socket lives long; it must not hold a pooled connection). The user
    returned is detached, with its columns loaded.
    """
    with conn.app.state.sessionmaker() as db:
        try:
            user = user_from_token(db, token)
        except AuthError as exc:
            raise WebSocketException(code=status.WS_1008_POLICY_VIOLATION, reason=exc.detail) from None
        db.expunge(user)
        return user


WebSocketUser = Annotated[User, Depends(get_websocket_user)]


def bus_of(request: HTTPConnection):
    """The app's bus bridge; 503 with what to do when this server runs without the device bus."""
    bus = getattr(request.app.state, "bus", None)
    if bus is None:
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE,
                            "This server runs without the device bus (REHAB_BUS_ENABLED=false): devices and sessions "
                            "are out of reach; start it with the bus enabled")
    return bus
