from __future__ import annotations

from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.db import AuditLog
from tests.backend.helpers import DEMO_PASSWORD


def test_admin_lists_and_creates_users(app_client: TestClient, auth_headers, db_session, demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    r = app_client.get("/api/v1/users", headers=admin)
    assert r.status_code == 200 and r.json()["total"] == 3
    assert {u["username"]: u["role"] for u in r.json()["items"]} == {
        "admin": "admin", "clinician": "clinician", "therapist": "therapist"
    }  # fmt: skip
    body = {"username": "nurse1", "full_name": "Nina Nurse", "role": "therapist", "password": "long-enough-pw"}
    r = app_client.post("/api/v1/users", json=body, headers=admin)
    assert r.status_code == 201
    created = r.json()
    assert set(created) == {"id", "username", "full_name", "role", "is_active", "created_at",
                            "locked_until"}
    assert auth_headers(app_client, "nurse1", "long-enough-pw")
    row = db_session.scalars(select(AuditLog).where(AuditLog.action == "user.create", AuditLog.user_id.is_not(None))).one()
    assert row.user_id == demo_clinic.users["admin"] and "password" not in str(row.after)
    r = app_client.post("/api/v1/users", json=body, headers=admin)
    assert (r.status_code, r.json()) == (409, {"detail": "A user named nurse1 already exists"})
    r = app_client.post("/api/v1/users", json={**body, "username": "x2", "password": "short"}, headers=admin)
    assert (r.status_code, r.json()["detail"]) == (422, "password: String should have at least 8 characters")


def test_only_admins_manage_users(app_client: TestClient, auth_headers) -> None:
    clinician = auth_headers(app_client, "clinician")
    r = app_client.get("/api/v1/users", headers=clinician)
    assert (r.status_code, r.json()) == (403, {"detail": "Your role (clinician) may not do this"})


def test_disable_change_role_and_reset_password(app_client: TestClient, auth_headers, db_session, demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    tid = demo_clinic.users["therapist"]
    r = app_client.patch(f"/api/v1/users/{tid}", json={"role": "clinician", "password": "a-new-password"}, headers=admin)
    assert r.status_code == 200 and r.json()["role"] == "clinician"
    assert app_client.post("/api/v1/auth/login", data={"username": "therapist", "password": DEMO_PASSWORD}).status_code == 401
    auth_headers(app_client, "therapist", "a-new-password")
    row = db_session.scalars(select(AuditLog).where(AuditLog.action == "user.update")).one()
    assert row.before == {"role": "therapist", "password": "(unchanged)"}
    assert row.after == {"role": "clinician", "password": "(changed)"}
    assert app_client.patch(f"/api/v1/users/{tid}", json={"is_active": False}, headers=admin).status_code == 200
    r = app_client.post("/api/v1/auth/login", data={"username": "therapist", "password": "a-new-password"})
    assert r.status_code == 403
    r = app_client.patch("/api/v1/users/99", json={"is_active": False}, headers=admin)
    assert (r.status_code, r.json()) == (404, {"detail": "User 99 not found"})


def test_admin_cannot_lock_themselves_out(app_client: TestClient, auth_headers, demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    aid = demo_clinic.users["admin"]
    for change in ({"is_active": False}, {"role": "therapist"}):
        r = app_client.patch(f"/api/v1/users/{aid}", json=change, headers=admin)
        assert r.status_code == 409
        assert r.json() == {"detail": "You cannot disable your own account or remove your own admin role"}


def test_ids_and_offsets_past_what_the_database_holds_are_422(app_client: TestClient, auth_headers) -> None:
    admin = auth_headers(app_client, "admin")
    for method in ("get", "patch"):
        r = app_client.request(method, "/api/v1/users/2147483648", json={"full_name": "x"}, headers=admin)
        assert (r.status_code, r.json()["detail"]) == (422, "user_id: Input should be less than or equal to "
                                                            "2147483647")
    r = app_client.get("/api/v1/users", params={"offset": 2**63}, headers=admin)
    assert (r.status_code, r.json()["detail"]) == (422, "offset: Input should be less than or equal to "
                                                        "9223372036854775807")


def test_a_name_with_a_nul_character_is_422(app_client: TestClient, auth_headers, demo_clinic) -> None:
    """PostgreSQL cannot store text holding NUL: it is refused with a 422 that says so."""
    admin = auth_headers(app_client, "admin")
    body = {"username": "nurse2", "full_name": "a\x00b", "role": "therapist", "password": "long-enough-pw"}
    r = app_client.post("/api/v1/users", json=body, headers=admin)
    assert (r.status_code, r.json()["detail"]) == (422, "full_name: must not contain the NUL character (\\u0000)")
    r = app_client.patch(f"/api/v1/users/{demo_clinic.users['therapist']}", json={"full_name": "a\x00b"},
                         headers=admin)
    assert (r.status_code, r.json()["detail"]) == (422, "full_name: must not contain the NUL character (\\u0000)")


def test_a_new_password_signs_the_account_out_everywhere(app_client: TestClient, auth_headers, demo_clinic) -> None:
    from datetime import UTC, datetime, timedelta

    from backend.auth.security import create_access_token
    from tests.backend.helpers import TEST_SECRET

    tid = demo_clinic.users["therapist"]
    earlier = datetime.now(UTC) - timedelta(seconds=5)  # a sign-in a few seconds ago (iat is whole seconds)
    old = {"Authorization": f"Bearer {create_access_token(tid, TEST_SECRET, 30, now=earlier)}"}
    assert app_client.get("/api/v1/auth/me", headers=old).status_code == 200
    admin = auth_headers(app_client, "admin")
    assert app_client.patch(f"/api/v1/users/{tid}", json={"full_name": "Tomas B."}, headers=admin).status_code == 200
    assert app_client.get("/api/v1/auth/me", headers=old).status_code == 200  # other changes keep the sign-in
    assert app_client.patch(f"/api/v1/users/{tid}", json={"password": "a-new-password"}, headers=admin).status_code == 200
    r = app_client.get("/api/v1/auth/me", headers=old)
    assert (r.status_code, r.json()) == (401, {"detail": "The password of this account was changed since this "
                                                         "sign-in; sign in again with the new one"})
    assert app_client.get("/api/v1/sessions", headers=old).status_code == 401
    fresh = auth_headers(app_client, "therapist", "a-new-password")
    assert app_client.get("/api/v1/auth/me", headers=fresh).status_code == 200
