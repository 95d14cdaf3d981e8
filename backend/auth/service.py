"""Signing in and resolving a token to its user (HTTP routes and the live WebSocket use the same code)."""

from __future__ import annotations

import jwt
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.auth.security import burn_verify_time, decode_access_token, verify_password
from backend.db import User
from backend.settings import Settings, get_settings

INVALID_CREDENTIALS = "Incorrect username or password"
INVALID_TOKEN = "Invalid or expired token; sign in again"
NOT_AUTHENTICATED = "Not authenticated"
ACCOUNT_DISABLED = "This account is disabled; ask an administrator"


class AuthError(Exception):
    """Authentication failed. ``status_code`` is the HTTP status to answer, ``detail`` the message to show."""

    status_code = 401

    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.detail = detail


class InvalidCredentials(AuthError):
    def __init__(self) -> None:
        super().__init__(INVALID_CREDENTIALS)


class InvalidToken(AuthError):
    def __init__(self, detail: str = INVALID_TOKEN) -> None:
        super().__init__(detail)


class AccountDisabled(AuthError):
    status_code = 403

    def __init__(self) -> None:
        super().__init__(ACCOUNT_DISABLED)


def authenticate(db: Session, username: str, password: str) -> User:
    """The user with these credentials; raises InvalidCredentials, or AccountDisabled (after a correct password)."""
    user = db.scalar(select(User).where(User.username == username))
    if user is None:
        burn_verify_time(password)
        raise InvalidCredentials()
    valid, new_hash = verify_password(password, user.password_hash)
    if not valid:
        raise InvalidCredentials()
    if not user.is_active:
        raise AccountDisabled()
    if new_hash is not None:  # hashing parameters changed since this password was set
        user.password_hash = new_hash
        db.commit()
    return user


def _settings_of(db: Session) -> Settings:
    settings = db.info.get("settings")  # the app's sessionmaker puts its settings there
    return settings if isinstance(settings, Settings) else get_settings()


def user_from_token(db: Session, token: str | None, *, secret_key: str | None = None) -> User:
    """The active user a bearer token names.

    Raises InvalidToken (401: missing, malformed, badly signed or expired token, or a deleted user) or
    AccountDisabled (403). The key defaults to the app's ``settings.secret_key`` (from ``db.info``).
    """
    if not token:
        raise InvalidToken(NOT_AUTHENTICATED)
    key = secret_key if secret_key is not None else _settings_of(db).secret_key
    try:
        claims = decode_access_token(token, key)
        user_id = int(claims["sub"])
    except (jwt.InvalidTokenError, KeyError, TypeError, ValueError):
        raise InvalidToken() from None
    user = db.get(User, user_id)
    if user is None:
        raise InvalidToken()
    if not user.is_active:
        raise AccountDisabled()
    return user
