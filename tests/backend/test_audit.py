from __future__ import annotations

from fastapi.testclient import TestClient

from backend.audit import changes, record
from backend.db import AuditLog, utcnow


def test_record_makes_values_json_safe(db_session) -> None:
    when = utcnow()
    row = record(db_session, None, "thing.update", "thing", 7, {"at": when}, {"at": None, "n": 1.5})
    db_session.commit()
    db_session.expunge_all()
    loaded = db_session.get(AuditLog, row.id)
    assert loaded is not None
    assert (loaded.user_id, loaded.entity_id, loaded.after) == (None, "7", {"at": None, "n": 1.5})
    assert loaded.before == {"at": when.isoformat().replace("+00:00", "Z")}
    assert loaded.at.tzinfo is not None


def test_changes_keeps_only_differences() -> None:
    assert changes({"a": 1, "b": 2}, {"a": 1, "b": 3, "c": None}) == ({"b": 2, "c": None}, {"b": 3, "c": None})


def test_admin_reads_the_audit_log_newest_first(app_client: TestClient, auth_headers, demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    pid = demo_clinic.patients["P-0001"]
    app_client.patch(f"/api/v1/patients/{pid}", json={"notes": "changed"}, headers=admin)
    r = app_client.get("/api/v1/audit", headers=admin)
    assert r.status_code == 200
    body = r.json()
    assert body["total"] == 6  # 3 users + 2 patients seeded, 1 update
    newest = body["items"][0]
    assert (newest["action"], newest["entity"], newest["entity_id"]) == ("patient.update", "patient", str(pid))
    assert newest["user_id"] == demo_clinic.users["admin"] and newest["after"] == {"notes": "changed"}
    r = app_client.get("/api/v1/audit", params={"entity": "patient", "entity_id": str(pid)}, headers=admin)
    assert [e["action"] for e in r.json()["items"]] == ["patient.update", "patient.create"]
    r = app_client.get("/api/v1/audit", headers=auth_headers(app_client, "clinician"))
    assert (r.status_code, r.json()) == (403, {"detail": "Your role (clinician) may not do this"})


def test_filters_past_what_the_database_holds_are_422(app_client: TestClient, auth_headers) -> None:
    admin = auth_headers(app_client, "admin")
    r = app_client.get("/api/v1/audit", params={"user_id": 2**31}, headers=admin)
    assert (r.status_code, r.json()["detail"]) == (422, "user_id: Input should be less than or equal to 2147483647")
    r = app_client.get("/api/v1/audit", params={"offset": 2**63}, headers=admin)
    assert (r.status_code, r.json()["detail"]) == (422, "offset: Input should be less than or equal to "
                                                        "9223372036854775807")


def test_filters_with_a_nul_character_are_422(app_client: TestClient, auth_headers) -> None:
    admin = auth_headers(app_client, "admin")
    for name in ("entity", "entity_id", "action"):
        r = app_client.get("/api/v1/audit", params={name: "a\x00b"}, headers=admin)
        assert (r.status_code, r.json()["detail"]) == (422, f"{name}: must not contain the NUL character (\\u0000)")
