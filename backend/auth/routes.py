"""``/api/v1/auth``: sign in (OAuth2 password form → short-lived bearer token), renew, sign out, who am I."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, Response, status
from fastapi.exceptions import RequestValidationError
from fastapi.security import OAuth2PasswordRequestForm

from backend.auth.schemas import Token
from backend.auth.security import create_access_token
from backend.auth.service import AuthError, InvalidCredentials, TooManyFailures, address_throttled, authenticate, revoke
from backend.auth.throttle import LoginThrottle
from backend.deps import CurrentUser, DbSession, oauth2_scheme
from backend.limits import NUL_REFUSED
from backend.users.schemas import UserPublic

router = APIRouter(prefix="/auth", tags=["auth"])


def _token_for(request: Request, user_id: int) -> Token:
    settings = request.app.state.settings
    return Token(access_token=create_access_token(user_id, settings.secret_key, settings.access_token_minutes),
                 expires_in=int(settings.access_token_minutes * 60))


def _http_error(exc: AuthError) -> HTTPException:
    headers = None
    if exc.status_code == 401:
        headers = {"WWW-Authenticate": "Bearer"}
    elif isinstance(exc, TooManyFailures):
        headers = {"Retry-After": str(exc.retry_after_s)}
    return HTTPException(exc.status_code, exc.detail, headers=headers)


@router.post(
    "/login",
    response_model=Token,
    responses={401: {"description": "Incorrect username or password"}, 403: {"description": "Account disabled"},
               429: {"description": "Account locked, or too many failed sign-ins from this address"}},
)
def login(request: Request, db: DbSession, form: Annotated[OAuth2PasswordRequestForm, Depends()]) -> Token:
    if "\x00" in form.username:  # no username holds one, and PostgreSQL cannot even compare text with it
        raise RequestValidationError([{"loc": ("body", "username"), "type": "value_error", "msg": NUL_REFUSED}])
    throttle: LoginThrottle = request.app.state.login_throttle
    address = request.client.host if request.client else "unknown"
    wait_s = throttle.blocked(address)
    if wait_s:
        raise _http_error(address_throttled(wait_s))
    try:
        user = authenticate(db, form.username, form.password, request.app.state.settings)
    except AuthError as exc:
        if isinstance(exc, (InvalidCredentials, TooManyFailures)):
            throttle.failed(address)
        raise _http_error(exc) from None
    return _token_for(request, user.id)


@router.post("/refresh", response_model=Token)
def refresh(request: Request, user: CurrentUser) -> Token:
    """A fresh token for a still-valid one: the dashboard renews before expiry while it is open."""
    return _token_for(request, user.id)


@router.post("/logout", status_code=status.HTTP_204_NO_CONTENT)
def logout(db: DbSession, _user: CurrentUser, token: Annotated[str | None, Depends(oauth2_scheme)]) -> Response:
    """Sign this token out: it is refused from now on, by the API and the live sockets."""
    assert token is not None  # CurrentUser has checked it
    revoke(db, token)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/me", response_model=UserPublic)
def me(user: CurrentUser) -> UserPublic:
    return UserPublic.model_validate(user)
