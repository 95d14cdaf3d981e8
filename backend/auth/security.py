"""Password hashing (pwdlib, Argon2id) and access tokens (PyJWT, HS256)."""

from __future__ import annotations

import secrets
from datetime import UTC, datetime, timedelta
from typing import Any

import jwt
from pwdlib import PasswordHash

ALGORITHM = "HS256"

# Argon2id with pwdlib's recommended parameters. Tests swap in a cheaper Argon2 instance (see
# tests/backend/conftest.py); hashes carry their own parameters, so verification works across both.
DEFAULT_PASSWORD_HASH = PasswordHash.recommended()
password_hash = DEFAULT_PASSWORD_HASH

# Verified against when the user does not exist, so a wrong username costs as long as a wrong password.
_DUMMY_HASH: str | None = None


def hash_password(password: str) -> str:
    return password_hash.hash(password)


def verify_password(password: str, hashed: str) -> tuple[bool, str | None]:
    """``(valid, new_hash)``: ``new_hash`` is set when the stored hash should be upgraded to current parameters."""
    return password_hash.verify_and_update(password, hashed)


def burn_verify_time(password: str) -> None:
    global _DUMMY_HASH
    if _DUMMY_HASH is None:
        _DUMMY_HASH = hash_password("not-a-real-password")
    password_hash.verify(password, _DUMMY_HASH)


def create_access_token(user_id: int, secret_key: str, minutes: float, *, now: datetime | None = None) -> str:
    """A signed token naming the user (``sub``), unique (``jti``: what signing out revokes), expiring."""
    now = now or datetime.now(UTC)
    claims: dict[str, Any] = {"sub": str(user_id), "jti": secrets.token_hex(16), "iat": now,
                              "exp": now + timedelta(minutes=minutes)}
    return jwt.encode(claims, secret_key, algorithm=ALGORITHM)


def decode_access_token(token: str, secret_key: str) -> dict[str, Any]:
    """The token's claims; raises ``jwt.InvalidTokenError`` (also for an expired one or a missing claim)."""
    return jwt.decode(token, secret_key, algorithms=[ALGORITHM], options={"require": ["sub", "exp", "jti"]})
