from __future__ import annotations

from datetime import UTC, datetime, timedelta

import jwt
import pytest
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient
from sqlalchemy import select, update
from starlette.websockets import WebSocketDisconnect

from backend.auth import AccountDisabled, InvalidToken, create_access_token, user_from_token
from backend.auth.security import DEFAULT_PASSWORD_HASH
from backend.db import User
from backend.deps import WebSocketUser
from tests.backend.helpers import DEMO_PASSWORD, TEST_SECRET, login


def test_login_returns_a_bearer_token_for_the_user(app_client: TestClient, demo_clinic) -> None:
    r = app_client.post("/api/v1/auth/login", data={"username": "clinician", "password": DEMO_PASSWORD})
    assert r.status_code == 200
    body = r.json()
    assert body == {"access_token": body["access_token"], "token_type": "bearer", "expires_in": 30 * 60}
    claims = jwt.decode(body["access_token"], TEST_SECRET, algorithms=["HS256"])
    assert claims["sub"] == str(demo_clinic.users["clinician"])
    assert abs(claims["exp"] - claims["iat"] - 30 * 60) <= 1  # settings.access_token_minutes
    assert len(claims["jti"]) == 32


@pytest.mark.parametrize("username,password", [("clinician", "wrong-password"), ("nobody", DEMO_PASSWORD)])
def test_wrong_user_or_password_is_401(app_client: TestClient, username: str, password: str) -> None:
    r = app_client.post("/api/v1/auth/login", data={"username": username, "password": password})
    assert r.status_code == 401
    assert r.json() == {"detail": "Incorrect username or password"}
    assert r.headers["www-authenticate"] == "Bearer"


def test_login_needs_the_form_fields(app_client: TestClient) -> None:
    r = app_client.post("/api/v1/auth/login", data={"username": "admin"})
    assert r.status_code == 422
    assert r.json()["detail"] == "password: Field required"


def test_disabled_account_is_403(app_client: TestClient, db_session) -> None:
    db_session.execute(update(User).where(User.username == "therapist").values(is_active=False))
    db_session.commit()
    r = app_client.post("/api/v1/auth/login", data={"username": "therapist", "password": DEMO_PASSWORD})
    assert r.status_code == 403
    assert r.json() == {"detail": "This account is disabled; ask an administrator"}


def test_me(app_client: TestClient, auth_headers, demo_clinic) -> None:
    r = app_client.get("/api/v1/auth/me", headers=auth_headers(app_client, "therapist"))
    assert r.status_code == 200
    assert r.json() == {
        "id": demo_clinic.users["therapist"],
        "username": "therapist",
        "full_name": "Tomas Berg",
        "role": "therapist",
    }


def test_no_token_is_401(app_client: TestClient) -> None:
    for path in ("/api/v1/patients", "/api/v1/auth/me", "/api/v1/patients/1"):
        r = app_client.get(path)
        assert r.status_code == 401, path
        assert r.json() == {"detail": "Not authenticated"}
        assert r.headers["www-authenticate"] == "Bearer"


def test_bad_and_expired_tokens_are_401(app_client: TestClient, demo_clinic) -> None:
    uid = demo_clinic.users["admin"]
    expired = create_access_token(uid, TEST_SECRET, 5, now=datetime.now(UTC) - timedelta(minutes=10))
    forged = create_access_token(uid, "another-secret-key-that-is-long-enough!!", 5)
    unknown_user = create_access_token(9999, TEST_SECRET, 5)
    for token in ("garbage", expired, forged, unknown_user):
        r = app_client.get("/api/v1/patients", headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 401
        assert r.json() == {"detail": "Invalid or expired token; sign in again"}


def test_token_of_a_user_disabled_later_is_403(app_client: TestClient, db_session) -> None:
    token = login(app_client, "clinician")
    db_session.execute(update(User).where(User.username == "clinician").values(is_active=False))
    db_session.commit()
    r = app_client.get("/api/v1/patients", headers={"Authorization": f"Bearer {token}"})
    assert r.status_code == 403
    assert r.json() == {"detail": "This account is disabled; ask an administrator"}


def test_user_from_token(app_client: TestClient, db_session, demo_clinic) -> None:
    token = login(app_client, "admin")
    user = user_from_token(db_session, token, secret_key=TEST_SECRET)
    assert user.username == "admin"
    with pytest.raises(InvalidToken, match="Invalid or expired token; sign in again"):
        user_from_token(db_session, token + "x", secret_key=TEST_SECRET)
    with pytest.raises(InvalidToken, match="Not authenticated"):
        user_from_token(db_session, None, secret_key=TEST_SECRET)
    db_session.execute(update(User).values(is_active=False))
    db_session.commit()
    with pytest.raises(AccountDisabled):
        user_from_token(db_session, token, secret_key=TEST_SECRET)


def test_app_sessions_carry_the_app_secret(app_client: TestClient) -> None:
    token = login(app_client, "admin")
    with app_client.app.state.sessionmaker() as db:  # type: ignore[attr-defined]
        assert user_from_token(db, token).username == "admin"  # no key given: the app's settings


def test_websocket_user_dependency(app_client: TestClient) -> None:
    app: FastAPI = app_client.app  # type: ignore[assignment]

    async def ws(websocket: WebSocket, user: WebSocketUser) -> None:
        await websocket.accept()
        await websocket.send_json({"username": user.username})
        await websocket.close()

    app.add_api_websocket_route("/api/v1/test-ws", ws)
    token = login(app_client, "therapist")
    with app_client.websocket_connect(f"/api/v1/test-ws?token={token}") as conn:
        assert conn.receive_json() == {"username": "therapist"}
    with pytest.raises(WebSocketDisconnect) as info:
        with app_client.websocket_connect("/api/v1/test-ws?token=bad") as conn:
            conn.receive_json()
    assert info.value.code == 1008
    assert info.value.reason == "Invalid or expired token; sign in again"


def test_production_hashing_is_argon2id_with_recommended_parameters() -> None:
    hashed = DEFAULT_PASSWORD_HASH.hash("s3cret-pass")
    assert hashed.startswith("$argon2id$") and "m=65536,t=3,p=4" in hashed
    assert DEFAULT_PASSWORD_HASH.verify("s3cret-pass", hashed)


def test_passwords_are_stored_hashed(db_session, demo_clinic) -> None:
    hashes = db_session.scalars(select(User.password_hash)).all()
    assert all(h.startswith("$argon2id$") and DEMO_PASSWORD not in h for h in hashes)
    assert len(set(hashes)) == 3  # salted separately


# --- signing out, renewing, lockout, throttling ---------------------------------------------------------


def test_logout_revokes_the_token_everywhere(app_client: TestClient, db_session) -> None:
    token = login(app_client, "therapist")
    headers = {"Authorization": f"Bearer {token}"}
    assert app_client.get("/api/v1/auth/me", headers=headers).status_code == 200
    r = app_client.post("/api/v1/auth/logout", headers=headers)
    assert r.status_code == 204 and r.content == b""
    r = app_client.get("/api/v1/auth/me", headers=headers)
    assert r.status_code == 401
    assert r.json() == {"detail": "This token was signed out; sign in again"}
    with pytest.raises(InvalidToken, match="This token was signed out"):
        user_from_token(db_session, token, secret_key=TEST_SECRET)
    assert app_client.post("/api/v1/auth/logout", headers=headers).status_code == 401
    other = login(app_client, "therapist")  # another sign-in of the same user is unaffected
    assert app_client.get("/api/v1/auth/me", headers={"Authorization": f"Bearer {other}"}).status_code == 200


def test_logout_purges_revocations_of_expired_tokens(app_client: TestClient, db_session, demo_clinic) -> None:
    uid = demo_clinic.users["admin"]
    old = create_access_token(uid, TEST_SECRET, 1, now=datetime.now(UTC) - timedelta(minutes=5))
    from backend.auth.service import revoke
    from backend.db.models import RevokedToken

    revoke(db_session, create_access_token(uid, TEST_SECRET, 1), secret_key=TEST_SECRET)
    db_session.add(RevokedToken(jti=jwt.decode(old, options={"verify_signature": False})["jti"], user_id=uid,
                                expires_at=datetime.now(UTC) - timedelta(minutes=4)))
    db_session.commit()
    assert len(db_session.scalars(select(RevokedToken)).all()) == 2
    app_client.post("/api/v1/auth/logout", headers={"Authorization": f"Bearer {login(app_client, 'admin')}"})
    db_session.expire_all()
    assert len(db_session.scalars(select(RevokedToken)).all()) == 2  # the expired one gone, this one added


def test_refresh_gives_a_new_token_for_a_valid_one(app_client: TestClient) -> None:
    token = login(app_client, "clinician")
    r = app_client.post("/api/v1/auth/refresh", headers={"Authorization": f"Bearer {token}"})
    assert r.status_code == 200
    fresh = r.json()["access_token"]
    assert fresh != token and r.json()["expires_in"] == 30 * 60
    assert app_client.get("/api/v1/auth/me", headers={"Authorization": f"Bearer {fresh}"}).json()["username"] == \
        "clinician"
    assert app_client.post("/api/v1/auth/refresh").status_code == 401


def _attempt(client: TestClient, username: str, password: str):
    return client.post("/api/v1/auth/login", data={"username": username, "password": password})


def test_five_wrong_passwords_lock_the_account(app_client: TestClient, auth_headers, db_session,
                                                demo_clinic) -> None:
    for _ in range(4):
        assert _attempt(app_client, "therapist", "wrong-password").status_code == 401
    r = _attempt(app_client, "therapist", "wrong-password")
    locked = "This account is locked after 5 failed sign-ins; try again in 15 minutes or ask an administrator to " \
             "unlock it"
    assert r.status_code == 429 and r.json() == {"detail": locked}
    assert r.headers["retry-after"] == "900"
    r = _attempt(app_client, "therapist", DEMO_PASSWORD)  # even the right password waits
    assert r.status_code == 429 and r.json() == {"detail": locked}
    other = _attempt(app_client, "clinician", DEMO_PASSWORD)  # other accounts are unaffected
    assert other.status_code == 200
    admin = auth_headers(app_client, "admin")
    uid = demo_clinic.users["therapist"]
    assert app_client.get(f"/api/v1/users/{uid}", headers=admin).json()["locked_until"] is not None
    audit = app_client.get("/api/v1/audit", params={"action": "user.lock"}, headers=admin).json()["items"]
    assert [(a["user_id"], a["entity_id"], a["after"]["reason"]) for a in audit] == \
        [(None, str(uid), "5 failed sign-ins")]
    r = app_client.post(f"/api/v1/users/{uid}/unlock", headers=admin)
    assert r.status_code == 200 and r.json()["locked_until"] is None
    assert _attempt(app_client, "therapist", DEMO_PASSWORD).status_code == 200
    assert [a["action"] for a in app_client.get("/api/v1/audit", params={"entity": "user"},
                                                 headers=admin).json()["items"]][:2] == ["user.unlock", "user.lock"]


def test_a_correct_password_resets_the_failure_count(app_client: TestClient, db_session) -> None:
    for _ in range(4):
        _attempt(app_client, "therapist", "wrong-password")
    assert _attempt(app_client, "therapist", DEMO_PASSWORD).status_code == 200
    for _ in range(4):
        assert _attempt(app_client, "therapist", "wrong-password").status_code == 401
    assert db_session.scalar(select(User.failed_logins).where(User.username == "therapist")) == 4


def test_a_lock_expires_by_itself(app_client: TestClient, db_session) -> None:
    db_session.execute(update(User).where(User.username == "therapist")
                       .values(locked_until=datetime.now(UTC) - timedelta(seconds=1)))
    db_session.commit()
    assert _attempt(app_client, "therapist", DEMO_PASSWORD).status_code == 200


def test_failed_sign_ins_from_one_address_are_throttled(make_client, demo_clinic) -> None:
    client = make_client(login_address_limit="3 per 1 minute")
    for username in ("nobody", "someone", "admin"):
        assert _attempt(client, username, "wrong-password").status_code == 401
    r = _attempt(client, "clinician", DEMO_PASSWORD)
    assert r.status_code == 429
    assert r.json() == {"detail": "Too many failed sign-ins from this address; try again in 1 minute"}
    assert 1 <= int(r.headers["retry-after"]) <= 60


def test_settings_refuse_the_default_or_a_short_secret_outside_development() -> None:
    from pydantic import ValidationError

    from backend.settings import DEFAULT_SECRET, Settings

    assert Settings(environment="development").secret_key == DEFAULT_SECRET
    for environment in ("test", "production"):
        with pytest.raises(ValidationError, match=f"development default, which is refused in {environment}"):
            Settings(environment=environment)
        with pytest.raises(ValidationError, match="shorter than 32 bytes"):
            Settings(environment=environment, secret_key="short")
    assert Settings(environment="production", secret_key=TEST_SECRET).secret_key == TEST_SECRET


def test_a_username_with_a_nul_character_is_422(app_client: TestClient) -> None:
    """No username holds NUL, and PostgreSQL cannot compare text with one: 422, not a database error."""
    r = app_client.post("/api/v1/auth/login", data={"username": "admin\x00", "password": DEMO_PASSWORD})
    assert r.status_code == 422
    assert r.json() == {"detail": "username: must not contain the NUL character (\\u0000)",
                        "errors": [{"field": "username", "message": "must not contain the NUL character (\\u0000)",
                                    "type": "value_error"}]}
