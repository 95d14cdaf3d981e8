"""``/api/v1/auth``: sign in (OAuth2 password form → bearer token) and who am I."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.security import OAuth2PasswordRequestForm

from backend.auth.schemas import Token
from backend.auth.security import create_access_token
from backend.auth.service import AuthError, authenticate
from backend.deps import CurrentUser, DbSession
from backend.limits import NUL_REFUSED
from backend.users.schemas import UserPublic

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post(
    "/login",
    response_model=Token,
    responses={401: {"description": "Incorrect username or password"}, 403: {"description": "Account disabled"}},
)
def login(request: Request, db: DbSession, form: Annotated[OAuth2PasswordRequestForm, Depends()]) -> Token:
    if "\x00" in form.username:  # no username holds one, and PostgreSQL cannot even compare text with it
        raise RequestValidationError([{"loc": ("body", "username"), "type": "value_error", "msg": NUL_REFUSED}])
    try:
        user = authenticate(db, form.username, form.password)
    except AuthError as exc:
        headers = {"WWW-Authenticate": "Bearer"} if exc.status_code == 401 else None
        raise HTTPException(exc.status_code, exc.detail, headers=headers) from None
    settings = request.app.state.settings
    return Token(access_token=create_access_token(user.id, settings.secret_key, settings.access_token_minutes))


@router.get("/me", response_model=UserPublic)
def me(user: CurrentUser) -> UserPublic:
    return UserPublic.model_validate(user)
