"""Helpers for backend tests (importable: ``from tests.backend.helpers import auth_headers, DEMO_PASSWORD``)."""

from __future__ import annotations

from fastapi.testclient import TestClient

DEMO_PASSWORD = "demo-password-for-tests"
TEST_SECRET = "test-secret-key-that-is-long-enough-for-hs256"  # ≥ 32 bytes: PyJWT warns on shorter HMAC keys


def login(client: TestClient, username: str, password: str = DEMO_PASSWORD) -> str:
    """An access token for ``username`` (fails the test if sign-in fails)."""
    response = client.post("/api/v1/auth/login", data={"username": username, "password": password})
    assert response.status_code == 200, response.text
    return response.json()["access_token"]


def auth_headers(client: TestClient, username: str, password: str = DEMO_PASSWORD) -> dict[str, str]:
    """``{"Authorization": "Bearer …"}`` for a demo user (admin, clinician, therapist) or any other account."""
    return {"Authorization": f"Bearer {login(client, username, password)}"}
