"""Signing in and resolving a token to its user (HTTP routes and the live WebSocket use the same code)."""

from __future__ import annotations

import math
from datetime import UTC, datetime, timedelta

import jwt
from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from backend.audit.service import record
from backend.auth.security import burn_verify_time, decode_access_token, verify_password
from backend.db import User
from backend.db.models import RevokedToken
from backend.settings import Settings, get_settings

INVALID_CREDENTIALS = "Incorrect username or password"
INVALID_TOKEN = "Invalid or expired token; sign in again"
NOT_AUTHENTICATED = "Not authenticated"
ACCOUNT_DISABLED = "This account is disabled; ask an administrator"
SIGNED_OUT = "This token was signed out; sign in again"
PASSWORD_CHANGED = "The password of this account was changed since this sign-in; sign in again with the new one"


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


class TooManyFailures(AuthError):
    """429: an account locked by failed sign-ins, or an address that failed too often. ``retry_after_s``."""

    status_code = 429

    def __init__(self, detail: str, retry_after_s: int) -> None:
        super().__init__(detail)
        self.retry_after_s = retry_after_s


def _minutes(seconds: float) -> str:
    minutes = max(1, math.ceil(seconds / 60))
    return f"{minutes} minute{'s' if minutes != 1 else ''}"


def account_locked(max_failures: int, seconds_left: float) -> TooManyFailures:
    return TooManyFailures(f"This account is locked after {max_failures} failed sign-ins; try again in "
                           f"{_minutes(seconds_left)} or ask an administrator to unlock it", math.ceil(seconds_left))


def address_throttled(seconds_left: float) -> TooManyFailures:
    return TooManyFailures(f"Too many failed sign-ins from this address; try again in {_minutes(seconds_left)}",
                           math.ceil(seconds_left))


def authenticate(db: Session, username: str, password: str, settings: Settings | None = None,
                 now: datetime | None = None) -> User:
    """The user with these credentials.

    Raises InvalidCredentials; AccountDisabled (after a correct password); TooManyFailures while the account is
    locked — ``settings.login_max_failures`` wrong passwords in a row lock it for ``login_lockout_minutes``
    (audited as ``user.lock`` by the system), and a correct password resets the count.
    """
    settings = settings or _settings_of(db)
    now = now or datetime.now(UTC)
    user = db.scalar(select(User).where(User.username == username))
    if user is None:
        burn_verify_time(password)
        raise InvalidCredentials()
    if user.locked_until is not None and user.locked_until > now:
        raise account_locked(settings.login_max_failures, (user.locked_until - now).total_seconds())
    valid, new_hash = verify_password(password, user.password_hash)
    if not valid:
        user.failed_logins += 1
        if user.failed_logins < settings.login_max_failures:
            db.commit()
            raise InvalidCredentials()
        user.failed_logins, user.locked_until = 0, now + timedelta(minutes=settings.login_lockout_minutes)
        record(db, None, "user.lock", "user", user.id, {"locked_until": None},
               {"locked_until": user.locked_until, "reason": f"{settings.login_max_failures} failed sign-ins"})
        db.commit()
        raise account_locked(settings.login_max_failures, settings.login_lockout_minutes * 60)
    if not user.is_active:
        raise AccountDisabled()
    if user.failed_logins or user.locked_until is not None:
        user.failed_logins, user.locked_until = 0, None
    if new_hash is not None:  # hashing parameters changed since this password was set
        user.password_hash = new_hash
    db.commit()
    return user


def revoke(db: Session, token: str, *, secret_key: str | None = None, now: datetime | None = None) -> None:
    """Sign a token out: its ``jti`` is refused from now on. Revocations of expired tokens are purged."""
    key = secret_key if secret_key is not None else _settings_of(db).secret_key
    claims = decode_access_token(token, key)
    now = now or datetime.now(UTC)
    db.execute(delete(RevokedToken).where(RevokedToken.expires_at < now))
    if db.get(RevokedToken, claims["jti"]) is None:
        db.add(RevokedToken(jti=claims["jti"], user_id=int(claims["sub"]),
                            expires_at=datetime.fromtimestamp(claims["exp"], UTC)))
    db.commit()


def _settings_of(db: Session) -> Settings:
    settings = db.info.get("settings")  # the app's sessionmaker puts its settings there
    return settings if isinstance(settings, Settings) else get_settings()


def user_from_token(db: Session, token: str | None, *, secret_key: str | None = None) -> User:
    """The active user a bearer token names.

    Raises InvalidToken (401: missing, malformed, badly signed, expired or signed-out token, or a deleted user) or
    AccountDisabled (403). The key defaults to the app's ``settings.secret_key`` (from ``db.info``).
    """
    if not token:
        raise InvalidToken(NOT_AUTHENTICATED)
    key = secret_key if secret_key is not None else _settings_of(db).secret_key
    try:
        claims = decode_access_token(token, key)
        user_id, jti = int(claims["sub"]), str(claims["jti"])
    except (jwt.InvalidTokenError, KeyError, TypeError, ValueError):
        raise InvalidToken() from None
    if db.get(RevokedToken, jti) is not None:
        raise InvalidToken(SIGNED_OUT)
    user = db.get(User, user_id)
    if user is None:
        raise InvalidToken()
    if not user.is_active:
        raise AccountDisabled()
    if user.tokens_valid_after is not None and _issued_at(claims) < user.tokens_valid_after:
        raise InvalidToken(PASSWORD_CHANGED)
    return user


def _issued_at(claims: dict) -> datetime:
    """The token's ``iat`` as a UTC datetime; a token without one counts as issued at the epoch."""
    try:
        return datetime.fromtimestamp(int(claims.get("iat", 0)), UTC)
    except (TypeError, ValueError, OverflowError):
        return datetime.fromtimestamp(0, UTC)
