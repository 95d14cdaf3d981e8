"""Session requests the backend refuses itself, before a device or the bus is involved (no Zenoh needed)."""

from __future__ import annotations

from fastapi.testclient import TestClient


def test_session_ids_past_what_the_database_holds_are_422(app_client: TestClient, auth_headers) -> None:
    """Session ids are 32-bit INTEGER columns on PostgreSQL: a larger one is a 422, never a database error."""
    therapist = auth_headers(app_client, "therapist")
    assert app_client.get("/api/v1/sessions/2147483647", headers=therapist).status_code == 404
    for method, tail in [("get", ""), ("get", "/events"), ("get", "/summary"), ("get", "/telemetry"),
                         ("get", "/export.csv"), ("get", "/viewer"), ("get", "/safety"), ("post", "/stop"), ("post", "/pause"),
                         ("post", "/estop")]:
        r = app_client.request(method, f"/api/v1/sessions/2147483648{tail}", headers=therapist)
        assert (r.status_code, r.json()["detail"]) == (422, "session_id: Input should be less than or equal to "
                                                            "2147483647"), tail
    r = app_client.get("/api/v1/sessions", params={"patient_id": 2**31, "offset": 2**63}, headers=therapist)
    assert (r.status_code, r.json()["detail"]) == (422, "patient_id: Input should be less than or equal to 2147483647; "
                                                        "offset: Input should be less than or equal to "
                                                        "9223372036854775807")
    body = {"patient_id": 2**31, "device_id": "pvsed-1", "controller": "tpi"}
    r = app_client.post("/api/v1/sessions", json=body, headers=therapist)
    assert (r.status_code, r.json()["detail"]) == (422, "patient_id: Input should be less than or equal to 2147483647")


def test_text_with_a_nul_character_is_422(app_client: TestClient, auth_headers) -> None:
    """PostgreSQL cannot store or compare text holding NUL: refused with a 422 that says so."""
    therapist = auth_headers(app_client, "therapist")
    r = app_client.get("/api/v1/sessions", params={"device_id": "pvsed-1\x00"}, headers=therapist)
    assert (r.status_code, r.json()["detail"]) == (422, "device_id: must not contain the NUL character (\\u0000)")
    r = app_client.get("/api/v1/sessions", params={"status": "running\x00"}, headers=therapist)
    assert r.status_code == 422 and r.json()["detail"].startswith("status.0: Input should be 'starting'")
    for field in ("device_id", "controller"):
        body = {"patient_id": 1, "device_id": "pvsed-1", "controller": "tpi", field: "a\x00b"}
        r = app_client.post("/api/v1/sessions", json=body, headers=therapist)
        assert (r.status_code, r.json()["detail"]) == (422, f"{field}: must not contain the NUL character (\\u0000)")
