"""A patient's progress (``GET /api/v1/patients/{id}/progress``): ended sessions with their summary numbers, on
both databases (the sessions are written to the database directly, with a ``summary`` as the recorder stores it)."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
from fastapi.testclient import TestClient

from backend.db.models import TherapySession

T0 = datetime(2026, 11, 2, 9, 0, tzinfo=UTC)

TPI_SUMMARY = {
    "duration_s": 60.0, "mean_abs_error": [0.05], "mean_stiffness": [12.5], "mean_stiffness_ref": [10.0],
    "mode_fractions": {"patient_in_charge": 0.4, "cooperation": 0.35, "robot_in_charge": 0.25},
    "patient_in_charge_share": 0.4, "mean_abs_tau_cmd": [1.2], "mean_abs_tau_h": [0.8], "range_of_motion": [1.2],
    "mean_tpi": 0.7,
}
PPC_SUMMARY = {
    "duration_s": 30.0, "mean_abs_error": [0.02, None], "mean_stiffness": [40.0, 42.0],
    "mean_stiffness_ref": [35.0, 35.0], "patient_in_charge_share": 0.1, "range_of_motion": [0.4, 0.9],
    "mean_abs_error_xy": [0.004, 0.006], "max_bound_violation": -0.001, "mean_jsi": 0.5,
}


def _session(demo_clinic, day: int, **fields) -> TherapySession:
    values = {"patient_id": demo_clinic.patients["P-0001"], "device_id": "pvsed-1", "controller": "tpi",
              "status": "stopped", "created_by_id": demo_clinic.users["therapist"],
              "created_at": T0 + timedelta(days=day), "started_at": T0 + timedelta(days=day, seconds=5),
              "stopped_at": T0 + timedelta(days=day, seconds=65), "summary": TPI_SUMMARY}
    values.update(fields)
    return TherapySession(**values)


@pytest.fixture
def history(db_session, demo_clinic) -> dict[str, int]:
    """P-0001: two TPI sessions, a cable-arm one, a faulted one without a summary, an interrupted one, and two
    that are not ended; P-0002: one of their own."""
    rows = {
        "tpi_1": _session(demo_clinic, 0),
        "ppc": _session(demo_clinic, 1, device_id="cable-arm-1", controller="prescribed_performance",
                        summary=PPC_SUMMARY),
        "tpi_2": _session(demo_clinic, 2, summary={**TPI_SUMMARY, "mean_abs_error": [0.03],
                                                   "patient_in_charge_share": 0.6}),
        "faulted": _session(demo_clinic, 3, status="faulted", summary=None, fault_reason="watchdog"),
        # started before tpi_2 although created after it: the order is the start's
        "interrupted": _session(demo_clinic, 4, status="interrupted", started_at=T0 + timedelta(days=1, hours=1),
                                stopped_at=None),
        "running": _session(demo_clinic, 5, status="running", stopped_at=None, summary=None),
        "paused": _session(demo_clinic, 6, status="paused", stopped_at=None, summary=None),
        "other_patient": _session(demo_clinic, 7, patient_id=demo_clinic.patients["P-0002"]),
    }
    db_session.add_all(rows.values())
    db_session.commit()
    return {name: row.id for name, row in rows.items()}


def _progress(client: TestClient, headers, patient_id: int, **params) -> dict:
    r = client.get(f"/api/v1/patients/{patient_id}/progress", params=params, headers=headers)
    assert r.status_code == 200, r.text
    return r.json()


def test_ended_sessions_oldest_first_with_their_numbers(app_client: TestClient, auth_headers, history,
                                                       demo_clinic) -> None:
    body = _progress(app_client, auth_headers(app_client, "therapist"), demo_clinic.patients["P-0001"])
    ids = [item["id"] for item in body["items"]]
    assert ids == [history[k] for k in ("tpi_1", "ppc", "interrupted", "tpi_2", "faulted")]
    assert body["total"] == 5 and body["patient_id"] == demo_clinic.patients["P-0001"]
    first, ppc, interrupted, _, faulted = body["items"]
    assert first["controller"] == "tpi" and first["device_id"] == "pvsed-1" and first["status"] == "stopped"
    assert first["started_at"].startswith("2026-11-02T09:00:05") and first["duration_s"] == 60.0
    assert first["stiffness_unit"] == "N·m/rad"
    assert first["summary"] == {"mean_abs_error": [0.05], "mean_abs_error_xy": None, "mean_stiffness": [12.5],
                                "mean_stiffness_ref": [10.0], "patient_in_charge_share": 0.4,
                                "range_of_motion": [1.2]}
    assert ppc["stiffness_unit"] == "N·m" and ppc["summary"]["mean_abs_error_xy"] == [0.004, 0.006]
    assert ppc["summary"]["mean_abs_error"] == [0.02, None]  # a joint without a value stays a gap
    assert interrupted["stopped_at"] is None and interrupted["duration_s"] == 60.0  # the recording's length
    assert faulted["status"] == "faulted" and faulted["summary"] is None


def test_pages_count_from_the_newest(app_client: TestClient, auth_headers, history, demo_clinic) -> None:
    headers = auth_headers(app_client, "admin")
    pid = demo_clinic.patients["P-0001"]
    newest = _progress(app_client, headers, pid, limit=2)
    older = _progress(app_client, headers, pid, limit=2, offset=2)
    oldest = _progress(app_client, headers, pid, limit=2, offset=4)
    assert [i["id"] for i in newest["items"]] == [history["tpi_2"], history["faulted"]]
    assert [i["id"] for i in older["items"]] == [history["ppc"], history["interrupted"]]
    assert [i["id"] for i in oldest["items"]] == [history["tpi_1"]]
    assert newest["total"] == older["total"] == oldest["total"] == 5


def test_a_patient_without_ended_sessions_has_an_empty_progress(app_client: TestClient, auth_headers,
                                                                 demo_clinic) -> None:
    body = _progress(app_client, auth_headers(app_client, "clinician"), demo_clinic.patients["P-0002"])
    assert body == {"patient_id": demo_clinic.patients["P-0002"], "items": [], "total": 0}


def test_odd_stored_summaries_read_as_gaps(app_client: TestClient, auth_headers, db_session, demo_clinic) -> None:
    """A summary is JSON: what is not a finite number there is "not measured", never a 500."""
    odd = {"mean_abs_error": "0.1", "mean_stiffness": [True, 3], "mean_stiffness_ref": None,
           "patient_in_charge_share": "half", "range_of_motion": [None, "1.0"], "mean_abs_error_xy": 5}
    db_session.add(_session(demo_clinic, 0, controller="someone_elses_law", summary=odd, started_at=None))
    db_session.commit()
    item, = _progress(app_client, auth_headers(app_client, "therapist"), demo_clinic.patients["P-0001"])["items"]
    assert item["summary"] == {"mean_abs_error": [], "mean_abs_error_xy": None, "mean_stiffness": [None, 3.0],
                               "mean_stiffness_ref": [], "patient_in_charge_share": None,
                               "range_of_motion": [None, None]}
    assert item["stiffness_unit"] == "" and item["duration_s"] is None
    assert item["started_at"].startswith("2026-11-02T09:00:00")  # never started: when it was created


def test_unknown_patient_bad_page_and_no_token(app_client: TestClient, auth_headers, demo_clinic) -> None:
    headers = auth_headers(app_client, "therapist")
    r = app_client.get("/api/v1/patients/999999/progress", headers=headers)
    assert r.status_code == 404 and r.json()["detail"] == "Patient 999999 not found"
    pid = demo_clinic.patients["P-0001"]
    r = app_client.get(f"/api/v1/patients/{pid}/progress", params={"limit": 501}, headers=headers)
    assert r.status_code == 422 and r.json()["detail"] == "limit: Input should be less than or equal to 500"
    assert app_client.get(f"/api/v1/patients/{pid}/progress").status_code == 401
