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
    assert set(body) == {"access_token", "token_type"} and body["token_type"] == "bearer"
    claims = jwt.decode(body["access_token"], TEST_SECRET, algorithms=["HS256"])
    assert claims["sub"] == str(demo_clinic.users["clinician"])
    assert abs(claims["exp"] - claims["iat"] - 480 * 60) <= 1  # settings.access_token_minutes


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


def test_a_username_with_a_nul_character_is_422(app_client: TestClient) -> None:
    """No username holds NUL, and PostgreSQL cannot compare text with one: 422, not a database error."""
    r = app_client.post("/api/v1/auth/login", data={"username": "admin\x00", "password": DEMO_PASSWORD})
    assert r.status_code == 422
    assert r.json() == {"detail": "username: must not contain the NUL character (\\u0000)",
                        "errors": [{"field": "username", "message": "must not contain the NUL character (\\u0000)",
                                    "type": "value_error"}]}
