"""Accounts: look-ups, creation and changes (audited; password hashes never reach the audit log)."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.audit import changes, record
from backend.auth.security import hash_password
from backend.db import ROLES, User
from backend.db.base import utcnow


class UsernameTaken(ValueError):
    def __init__(self, username: str) -> None:
        super().__init__(f"A user named {username} already exists")


def get_user(db: Session, user_id: int) -> User | None:
    return db.get(User, user_id)


def get_by_username(db: Session, username: str) -> User | None:
    return db.scalar(select(User).where(User.username == username))


def count_users(db: Session) -> int:
    return db.scalar(select(func.count()).select_from(User)) or 0


def list_users(db: Session, *, offset: int = 0, limit: int = 100) -> tuple[list[User], int]:
    rows = db.scalars(select(User).order_by(User.id).offset(offset).limit(limit)).all()
    return list(rows), count_users(db)


def _snapshot(user: User) -> dict[str, object]:
    return {"username": user.username, "full_name": user.full_name, "role": user.role, "is_active": user.is_active}


def create_user(
    db: Session,
    *,
    username: str,
    password: str,
    role: str,
    full_name: str = "",
    by: User | None = None,
    commit: bool = True,
) -> User:
    """A new active account; raises UsernameTaken. ``by`` is who did it (None: the system)."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, not {role!r}")
    if get_by_username(db, username) is not None:
        raise UsernameTaken(username)
    user = User(username=username, full_name=full_name, role=role, password_hash=hash_password(password))
    db.add(user)
    db.flush()
    record(db, by, "user.create", "user", user.id, None, _snapshot(user))
    if commit:
        db.commit()
    return user


def update_user(
    db: Session,
    user: User,
    *,
    by: User | None,
    full_name: str | None = None,
    role: str | None = None,
    is_active: bool | None = None,
    password: str | None = None,
) -> User:
    before = _snapshot(user)
    if full_name is not None:
        user.full_name = full_name
    if role is not None:
        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, not {role!r}")
        user.role = role
    if is_active is not None:
        user.is_active = is_active
    old, new = changes(before, _snapshot(user))
    if password is not None:
        user.password_hash = hash_password(password)
        # signs the account out everywhere; a token issued later in this same second stays valid (iat is whole s)
        user.tokens_valid_after = utcnow().replace(microsecond=0)
        old["password"], new["password"] = "(unchanged)", "(changed)"
    if new:
        record(db, by, "user.update", "user", user.id, old, new)
    db.commit()
    return user


def unlock_user(db: Session, user: User, *, by: User) -> User:
    """Lift a lockout by failed sign-ins (and forget the failures so far)."""
    if user.locked_until is not None or user.failed_logins:
        record(db, by, "user.unlock", "user", user.id, {"locked_until": user.locked_until}, {"locked_until": None})
        user.locked_until, user.failed_logins = None, 0
        db.commit()
    return user
