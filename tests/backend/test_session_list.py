"""The session list's filters and pages (no bus: the sessions are written to the database directly)."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
from fastapi.testclient import TestClient

from backend.db.models import TherapySession

T0 = datetime(2026, 11, 2, 9, 0, tzinfo=UTC)


@pytest.fixture
def sessions(db_session, demo_clinic) -> list[int]:
    """Twelve sessions a day apart: patients alternate, devices and statuses cycle."""
    statuses = ["stopped", "faulted", "interrupted", "running"]
    rows = []
    for i in range(12):
        rows.append(TherapySession(
            patient_id=demo_clinic.patients["P-0001" if i % 2 == 0 else "P-0002"],
            device_id="pvsed-1" if i % 3 else "cable-arm-1", controller="tpi" if i % 3 else "prescribed_performance",
            status=statuses[i % 4], created_by_id=demo_clinic.users["therapist"], created_at=T0 + timedelta(days=i)))
    db_session.add_all(rows)
    db_session.commit()
    return [r.id for r in rows]


def _ids(client: TestClient, headers, **params) -> tuple[list[int], int]:
    r = client.get("/api/v1/sessions", params=params, headers=headers)
    assert r.status_code == 200, r.text
    return [s["id"] for s in r.json()["items"]], r.json()["total"]


def test_filters_combine(app_client: TestClient, auth_headers, sessions, demo_clinic) -> None:
    headers = auth_headers(app_client, "clinician")
    everything, total = _ids(app_client, headers)
    assert total == 12 and everything == sorted(sessions, reverse=True)  # newest first
    ids, total = _ids(app_client, headers, patient_id=demo_clinic.patients["P-0002"])
    assert total == 6 and ids == sessions[1::2][::-1]
    assert _ids(app_client, headers, device_id="cable-arm-1") == (sessions[::3][::-1], 4)
    assert _ids(app_client, headers, controller="prescribed_performance")[1] == 4
    assert _ids(app_client, headers, status="interrupted") == (sessions[2::4][::-1], 3)
    ids, total = _ids(app_client, headers, status=["stopped", "faulted"])
    assert total == 6 and set(ids) == set(sessions[0::4] + sessions[1::4])
    ids, total = _ids(app_client, headers, created_from=(T0 + timedelta(days=3)).isoformat(),
                      created_to=(T0 + timedelta(days=6)).isoformat())
    assert ids == sessions[3:6][::-1] and total == 3  # from inclusive, to exclusive
    ids, total = _ids(app_client, headers, patient_id=demo_clinic.patients["P-0001"], status="running",
                      created_from=T0.isoformat())
    assert total == 0 and ids == []  # P-0001 has the even sessions, "running" is every fourth from 3


def test_pages(app_client: TestClient, auth_headers, sessions) -> None:
    headers = auth_headers(app_client, "therapist")
    first, total = _ids(app_client, headers, limit=5)
    second, _ = _ids(app_client, headers, limit=5, offset=5)
    last, _ = _ids(app_client, headers, limit=5, offset=10)
    assert total == 12 and first + second + last == sorted(sessions, reverse=True) and len(last) == 2


@pytest.mark.parametrize("params,detail", [
    ({"status": "lost"}, "status.0: Input should be 'starting', 'running', 'paused', 'stopped', 'faulted' or "
                         "'interrupted'"),
    ({"created_from": "2026-11-01T00:00:00"}, "created_from: Input should have timezone info"),
    ({"limit": 0}, "limit: Input should be greater than or equal to 1"),
    ({"patient_id": 0}, "patient_id: Input should be greater than or equal to 1"),
    ({"colour": "red"}, "colour: Extra inputs are not permitted"),
])
def test_bad_filters_are_422_naming_the_parameter(app_client: TestClient, auth_headers, params, detail) -> None:
    r = app_client.get("/api/v1/sessions", params=params, headers=auth_headers(app_client, "clinician"))
    assert r.status_code == 422
    assert r.json()["detail"] == detail


def test_a_page_costs_the_same_few_queries_however_many_patients_it_shows(app_client: TestClient, auth_headers,
                                                                           db_session, demo_clinic) -> None:
    """No query per row: the page's patients and preset versions are loaded together."""
    from sqlalchemy import event

    from backend.patients.schemas import PatientCreate
    from backend.patients.service import create_patient

    for i in range(20):
        patient = create_patient(db_session, PatientCreate(code=f"Q-{i:04d}", full_name=f"Q {i}", height_m=1.7,
                                                           mass_kg=70, forearm_length_m=0.45, affected_side="left"),
                                 None)
        db_session.add(TherapySession(patient_id=patient.id, device_id="pvsed-1", controller="tpi",
                                      status="stopped", created_by_id=demo_clinic.users["therapist"],
                                      summary={"mean_deviation_rad": 0.1}))
    db_session.commit()
    headers = auth_headers(app_client, "clinician")
    engine = app_client.app.state.engine
    statements: list[str] = []
    listener = lambda *args: statements.append(args[2])  # noqa: E731  (conn, cursor, statement, …)
    event.listen(engine, "before_cursor_execute", listener)
    try:
        r = app_client.get("/api/v1/sessions", params={"limit": 50}, headers=headers)
    finally:
        event.remove(engine, "before_cursor_execute", listener)
    assert r.status_code == 200 and len(r.json()["items"]) == 20
    assert {s["patient_code"] for s in r.json()["items"]} == {f"Q-{i:04d}" for i in range(20)}
    on_sessions = [s for s in statements if "sessions" in s and "summary" in s]
    assert on_sessions == []  # the summaries are not read for a list
    assert len(statements) <= 6, statements  # the user, the revocation check, the count, the page, patients
