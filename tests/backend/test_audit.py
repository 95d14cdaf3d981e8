from __future__ import annotations

from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import text
from sqlalchemy.exc import DatabaseError

from backend.audit import changes, record
from backend.db import AuditLog, AuditLogIsAppendOnly, utcnow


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
    assert body["total"] == 9  # 3 users + 2 patients + 3 devices seeded, 1 update
    newest = body["items"][0]
    assert (newest["action"], newest["entity"], newest["entity_id"]) == ("patient.update", "patient", str(pid))
    assert newest["user_id"] == demo_clinic.users["admin"] and newest["after"] == {"notes": "changed"}
    r = app_client.get("/api/v1/audit", params={"entity": "patient", "entity_id": str(pid)}, headers=admin)
    assert [e["action"] for e in r.json()["items"]] == ["patient.update", "patient.create"]
    r = app_client.get("/api/v1/audit", headers=auth_headers(app_client, "clinician"))
    assert (r.status_code, r.json()) == (403, {"detail": "Your role (clinician) may not do this"})



def test_entries_carry_the_client_address_of_the_request(app_client: TestClient, auth_headers,
                                                          demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    pid = demo_clinic.patients["P-0002"]
    app_client.patch(f"/api/v1/patients/{pid}", json={"notes": "from the clinic"}, headers=admin)
    newest = app_client.get("/api/v1/audit", headers=admin).json()["items"][0]
    assert newest["action"] == "patient.update"
    assert newest["client_address"] == "testclient"  # what Starlette's test client reports as its peer
    seeded = app_client.get("/api/v1/audit", params={"action": "patient.create"}, headers=admin).json()["items"]
    assert {e["client_address"] for e in seeded} == {None}  # the seed ran outside any request


def test_audit_filters_by_action_prefix_and_time(app_client: TestClient, auth_headers, demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    r = app_client.get("/api/v1/audit", params={"action": "user."}, headers=admin)
    assert [e["action"] for e in r.json()["items"]] == ["user.create"] * 3
    now = utcnow()
    later = (now + timedelta(hours=1)).isoformat()
    earlier = (now - timedelta(hours=1)).isoformat()
    assert app_client.get("/api/v1/audit", params={"since": later}, headers=admin).json()["total"] == 0
    assert app_client.get("/api/v1/audit", params={"since": earlier, "until": later},
                          headers=admin).json()["total"] == 8
    r = app_client.get("/api/v1/audit", params={"since": "2026-01-01T00:00:00"}, headers=admin)
    assert r.status_code == 422 and r.json()["detail"] == "since: Input should have timezone info"


def test_the_orm_refuses_to_change_or_delete_audit_rows(db_session) -> None:
    row = record(db_session, None, "thing.create", "thing", 1, None, {"n": 1})
    db_session.commit()
    row.action = "thing.forged"
    with pytest.raises(AuditLogIsAppendOnly):
        db_session.commit()
    db_session.rollback()
    db_session.delete(db_session.get(AuditLog, row.id))
    with pytest.raises(AuditLogIsAppendOnly):
        db_session.commit()


@pytest.mark.parametrize("statement", ["UPDATE audit_log SET action = 'forged'", "DELETE FROM audit_log"])
def test_the_database_refuses_to_change_or_delete_audit_rows(db_session, statement: str) -> None:
    """Whatever the client (plain SQL, another program with the same credentials), not only this code."""
    record(db_session, None, "thing.create", "thing", 1, None, {"n": 1})
    db_session.commit()
    with pytest.raises(DatabaseError, match="the audit log is append-only"):
        db_session.execute(text(statement))
    db_session.rollback()
    assert db_session.scalar(text("SELECT action FROM audit_log")) == "thing.create"


def test_postgresql_refuses_to_truncate_the_audit_log(db_session) -> None:
    if db_session.bind.dialect.name != "postgresql":
        pytest.skip("SQLite has no TRUNCATE")
    with pytest.raises(DatabaseError, match=r"append-only.*TRUNCATE refused"):
        db_session.execute(text("TRUNCATE audit_log"))
    db_session.rollback()


def test_who_opened_a_patient_record_or_exported_a_session_is_audited(app_client: TestClient, auth_headers,
                                                                       db_session, demo_clinic) -> None:
    from backend.db.models import TherapySession

    pid = demo_clinic.patients["P-0001"]
    session = TherapySession(patient_id=pid, device_id="pvsed-1", controller="tpi", status="stopped",
                             created_by_id=demo_clinic.users["therapist"])
    db_session.add(session)
    db_session.commit()
    therapist = auth_headers(app_client, "therapist")
    assert app_client.get(f"/api/v1/patients/{pid}", headers=therapist).status_code == 200
    r = app_client.get(f"/api/v1/sessions/{session.id}/export.csv", headers=therapist)
    assert r.status_code == 200 and r.text.startswith("#")
    admin = auth_headers(app_client, "admin")
    rows = app_client.get("/api/v1/audit", params={"user_id": demo_clinic.users["therapist"]},
                          headers=admin).json()["items"]
    assert [(e["action"], e["entity_id"], e["after"], e["client_address"]) for e in rows] == [
        ("session.export", str(session.id), {"format": "csv"}, "testclient"),
        ("patient.view", str(pid), None, "testclient"),
    ]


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
