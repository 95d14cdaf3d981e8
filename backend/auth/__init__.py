"""Authentication: Argon2 password hashes, JWT bearer tokens, the login route, ``user_from_token``."""

from backend.auth.security import create_access_token, decode_access_token, hash_password, verify_password
from backend.auth.service import (
    AccountDisabled,
    AuthError,
    InvalidCredentials,
    InvalidToken,
    authenticate,
    user_from_token,
)

__all__ = [
    "AccountDisabled",
    "AuthError",
    "InvalidCredentials",
    "InvalidToken",
    "authenticate",
    "create_access_token",
    "decode_access_token",
    "hash_password",
    "user_from_token",
    "verify_password",
]
