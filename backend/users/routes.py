"""``/api/v1/users`` (admin only): accounts and roles."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, status

from backend.deps import AdminUser, DbSession
from backend.limits import Offset, RowId
from backend.users import service
from backend.users.schemas import UserCreate, UserOut, UserPage, UserUpdate

router = APIRouter(prefix="/users", tags=["users"])


@router.get("", response_model=UserPage)
def list_users(
    db: DbSession,
    _admin: AdminUser,
    offset: Offset = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
) -> UserPage:
    rows, total = service.list_users(db, offset=offset, limit=limit)
    return UserPage(items=[UserOut.model_validate(u) for u in rows], total=total)


@router.post("", response_model=UserOut, status_code=status.HTTP_201_CREATED)
def create_user(body: UserCreate, db: DbSession, admin: AdminUser) -> UserOut:
    try:
        user = service.create_user(
            db, username=body.username, password=body.password, role=body.role, full_name=body.full_name, by=admin
        )
    except service.UsernameTaken as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return UserOut.model_validate(user)


@router.get("/{user_id}", response_model=UserOut)
def get_user(user_id: RowId, db: DbSession, _admin: AdminUser) -> UserOut:
    user = service.get_user(db, user_id)
    if user is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"User {user_id} not found")
    return UserOut.model_validate(user)


@router.patch("/{user_id}", response_model=UserOut)
def update_user(user_id: RowId, body: UserUpdate, db: DbSession, admin: AdminUser) -> UserOut:
    user = service.get_user(db, user_id)
    if user is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"User {user_id} not found")
    if user.id == admin.id and (body.is_active is False or (body.role is not None and body.role != "admin")):
        raise HTTPException(
            status.HTTP_409_CONFLICT, "You cannot disable your own account or remove your own admin role"
        )
    user = service.update_user(
        db, user, by=admin, full_name=body.full_name, role=body.role, is_active=body.is_active, password=body.password
    )
    return UserOut.model_validate(user)


@router.post("/{user_id}/unlock", response_model=UserOut)
def unlock_user(user_id: RowId, db: DbSession, admin: AdminUser) -> UserOut:
    """Let a user locked out by failed sign-ins try again now."""
    user = service.get_user(db, user_id)
    if user is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"User {user_id} not found")
    return UserOut.model_validate(service.unlock_user(db, user, by=admin))
