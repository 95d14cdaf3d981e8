from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.db import AuditLog

FIELDS = {
    "id", "code", "full_name", "birth_year", "height_m", "mass_kg", "forearm_length_m", "affected_side",
    "rom_min_rad", "rom_max_rad", "notes", "archived", "created_at", "updated_at",
}  # fmt: skip


def new_patient(**overrides: Any) -> dict[str, Any]:
    body: dict[str, Any] = {
        "code": "P-0100",
        "full_name": "Carla Test",
        "birth_year": 1970,
        "height_m": 1.72,
        "mass_kg": 70.5,
        "forearm_length_m": 0.45,
        "affected_side": "right",
        "rom_min_rad": 0.2,
        "rom_max_rad": 2.0,
        "notes": "test record",
    }
    body.update(overrides)
    return body


@pytest.fixture
def clinician(app_client: TestClient, auth_headers) -> dict[str, str]:
    return auth_headers(app_client, "clinician")


def test_list_shows_the_demo_patients(app_client: TestClient, auth_headers) -> None:
    r = app_client.get("/api/v1/patients", headers=auth_headers(app_client, "therapist"))
    assert r.status_code == 200
    body = r.json()
    assert body["total"] == 2
    assert [p["code"] for p in body["items"]] == ["P-0001", "P-0002"]
    assert set(body["items"][0]) == FIELDS
    first = body["items"][0]
    assert first["affected_side"] == "left" and first["archived"] is False
    assert first["created_at"].endswith("Z") or first["created_at"].endswith("+00:00")


def test_search_by_code_or_name_case_insensitive(app_client: TestClient, clinician) -> None:
    for q, codes in [("p-0002", ["P-0002"]), ("ANNA", ["P-0001"]), ("demo patient", ["P-0001", "P-0002"]),
                     ("nobody", []), ("%", [])]:  # fmt: skip
        r = app_client.get("/api/v1/patients", params={"q": q}, headers=clinician)
        assert r.status_code == 200
        assert [p["code"] for p in r.json()["items"]] == codes, q
        assert r.json()["total"] == len(codes)


def test_pagination_and_archived(app_client: TestClient, clinician) -> None:
    for i in range(5):
        assert app_client.post("/api/v1/patients", json=new_patient(code=f"Q-{i}"), headers=clinician).status_code == 201
    r = app_client.get("/api/v1/patients", params={"offset": 2, "limit": 3}, headers=clinician)
    assert r.json()["total"] == 7 and [p["code"] for p in r.json()["items"]] == ["Q-0", "Q-1", "Q-2"]
    pid = r.json()["items"][0]["id"]
    assert app_client.patch(f"/api/v1/patients/{pid}", json={"archived": True}, headers=clinician).status_code == 200
    assert app_client.get("/api/v1/patients", headers=clinician).json()["total"] == 6
    r = app_client.get("/api/v1/patients", params={"include_archived": True}, headers=clinician)
    assert r.json()["total"] == 7
    assert app_client.get("/api/v1/patients", params={"limit": 0}, headers=clinician).status_code == 422


def test_create_and_get(app_client: TestClient, clinician) -> None:
    r = app_client.post("/api/v1/patients", json=new_patient(), headers=clinician)
    assert r.status_code == 201
    created = r.json()
    assert set(created) == FIELDS
    assert {k: created[k] for k in new_patient()} == new_patient()
    r = app_client.get(f"/api/v1/patients/{created['id']}", headers=clinician)
    assert r.status_code == 200 and r.json() == created


def test_create_minimal(app_client: TestClient, clinician) -> None:
    body = {k: v for k, v in new_patient().items() if k not in {"birth_year", "rom_min_rad", "rom_max_rad", "notes"}}
    r = app_client.post("/api/v1/patients", json=body, headers=clinician)
    assert r.status_code == 201
    assert (r.json()["birth_year"], r.json()["rom_min_rad"], r.json()["notes"]) == (None, None, "")


def test_get_unknown_is_404(app_client: TestClient, clinician) -> None:
    r = app_client.get("/api/v1/patients/42", headers=clinician)
    assert r.status_code == 404
    assert r.json() == {"detail": "Patient 42 not found"}


def test_duplicate_code_is_409(app_client: TestClient, clinician) -> None:
    r = app_client.post("/api/v1/patients", json=new_patient(code="P-0001"), headers=clinician)
    assert r.status_code == 409
    assert r.json() == {"detail": "A patient with code P-0001 already exists"}


@pytest.mark.parametrize(
    "overrides,detail",
    [
        ({"mass_kg": 400}, "mass_kg: Input should be less than or equal to 300"),
        ({"height_m": 0.3}, "height_m: Input should be greater than or equal to 0.5"),
        ({"forearm_length_m": 0.9}, "forearm_length_m: Input should be less than or equal to 0.7"),
        ({"affected_side": "both"}, "affected_side: Input should be 'left' or 'right'"),
        ({"code": "  "}, "code: String should have at least 1 character"),
        ({"rom_min_rad": 2.0, "rom_max_rad": 1.0}, "rom_min_rad (2.0) must be less than rom_max_rad (1.0)"),
        ({"colour": "blue"}, "colour: Extra inputs are not permitted"),
    ],
)
def test_invalid_input_is_422_naming_the_field(app_client: TestClient, clinician, overrides, detail) -> None:
    r = app_client.post("/api/v1/patients", json=new_patient(**overrides), headers=clinician)
    assert r.status_code == 422
    assert r.json()["detail"] == detail
    assert r.json()["errors"][0]["field"] == ("" if "rom_min_rad (" in detail else next(iter(overrides)))


def test_therapist_may_read_but_not_write(app_client: TestClient, auth_headers, demo_clinic) -> None:
    therapist = auth_headers(app_client, "therapist")
    r = app_client.post("/api/v1/patients", json=new_patient(), headers=therapist)
    assert r.status_code == 403
    assert r.json() == {"detail": "Your role (therapist) may not do this"}
    pid = demo_clinic.patients["P-0001"]
    r = app_client.patch(f"/api/v1/patients/{pid}", json={"notes": "x"}, headers=therapist)
    assert r.status_code == 403
    assert app_client.get(f"/api/v1/patients/{pid}", headers=therapist).status_code == 200


def test_admin_may_write(app_client: TestClient, auth_headers) -> None:
    r = app_client.post("/api/v1/patients", json=new_patient(), headers=auth_headers(app_client, "admin"))
    assert r.status_code == 201


def test_create_is_audited(app_client: TestClient, clinician, db_session, demo_clinic) -> None:
    pid = app_client.post("/api/v1/patients", json=new_patient(), headers=clinician).json()["id"]
    row = db_session.scalar(select(AuditLog).where(AuditLog.entity == "patient", AuditLog.entity_id == str(pid)))
    assert row is not None
    assert (row.action, row.user_id, row.before) == ("patient.create", demo_clinic.users["clinician"], None)
    assert row.after is not None and row.after["code"] == "P-0100" and row.after["mass_kg"] == 70.5


def test_patch_changes_only_what_is_sent_and_audits_before_after(
    app_client: TestClient, clinician, db_session, demo_clinic
) -> None:
    pid = demo_clinic.patients["P-0002"]
    before = app_client.get(f"/api/v1/patients/{pid}", headers=clinician).json()
    r = app_client.patch(f"/api/v1/patients/{pid}", json={"mass_kg": 80.0, "rom_max_rad": None}, headers=clinician)
    assert r.status_code == 200
    after = r.json()
    assert after["mass_kg"] == 80.0 and after["rom_max_rad"] is None
    assert {k: v for k, v in after.items() if k not in {"mass_kg", "rom_max_rad", "updated_at"}} == {
        k: v for k, v in before.items() if k not in {"mass_kg", "rom_max_rad", "updated_at"}
    }
    assert after["updated_at"] >= before["updated_at"]
    row = db_session.scalars(select(AuditLog).where(AuditLog.action == "patient.update")).one()
    assert row.user_id == demo_clinic.users["clinician"]
    assert row.before == {"mass_kg": 84.0, "rom_max_rad": 1.75}
    assert row.after == {"mass_kg": 80.0, "rom_max_rad": None}
    # sending the same values again changes nothing and writes no audit row
    assert app_client.patch(f"/api/v1/patients/{pid}", json={"mass_kg": 80.0}, headers=clinician).status_code == 200
    assert len(db_session.scalars(select(AuditLog).where(AuditLog.action == "patient.update")).all()) == 1


def test_patch_archive_is_audited_as_such(app_client: TestClient, clinician, db_session, demo_clinic) -> None:
    pid = demo_clinic.patients["P-0001"]
    assert app_client.patch(f"/api/v1/patients/{pid}", json={"archived": True}, headers=clinician).json()["archived"]
    row = db_session.scalars(select(AuditLog).order_by(AuditLog.id.desc())).first()
    assert row is not None and row.action == "patient.archive" and row.after == {"archived": True}


def test_patch_errors(app_client: TestClient, clinician, demo_clinic) -> None:
    pid = demo_clinic.patients["P-0001"]
    r = app_client.patch("/api/v1/patients/42", json={"notes": "x"}, headers=clinician)
    assert (r.status_code, r.json()) == (404, {"detail": "Patient 42 not found"})
    r = app_client.patch(f"/api/v1/patients/{pid}", json={"code": "P-0002"}, headers=clinician)
    assert (r.status_code, r.json()) == (409, {"detail": "A patient with code P-0002 already exists"})
    r = app_client.patch(f"/api/v1/patients/{pid}", json={"mass_kg": None}, headers=clinician)
    assert (r.status_code, r.json()["detail"]) == (422, "mass_kg may not be null")
    r = app_client.patch(f"/api/v1/patients/{pid}", json={"mass_kg": 5}, headers=clinician)
    assert (r.status_code, r.json()["detail"]) == (422, "mass_kg: Input should be greater than or equal to 10")
    # the stored rom_max_rad is 2.27: a new minimum above it is refused
    r = app_client.patch(f"/api/v1/patients/{pid}", json={"rom_min_rad": 2.5}, headers=clinician)
    assert r.status_code == 422
    assert r.json() == {"detail": "rom_min_rad (2.5) must be less than rom_max_rad (2.27)"}
    r = app_client.patch(f"/api/v1/patients/{pid}", json={"code": "P-0001"}, headers=clinician)  # its own code
    assert r.status_code == 200


def test_ids_and_offsets_past_what_the_database_holds_are_422(app_client: TestClient, clinician) -> None:
    """Ids are 32-bit INTEGER columns on PostgreSQL and OFFSET a 64-bit integer: past them, 422 (not a 500)."""
    assert app_client.get("/api/v1/patients/2147483647", headers=clinician).status_code == 404
    for method, url in [("get", "/api/v1/patients/2147483648"), ("patch", "/api/v1/patients/2147483648"),
                        ("get", "/api/v1/patients/2147483648/calibrations"),
                        ("get", "/api/v1/patients/1/calibrations/2147483648")]:
        r = app_client.request(method, url, json={"notes": "x"} if method == "patch" else None, headers=clinician)
        assert r.status_code == 422, (method, url)
        name = "calibration_id" if url.endswith("calibrations/2147483648") else "patient_id"
        assert r.json()["detail"] == f"{name}: Input should be less than or equal to 2147483647"
    r = app_client.get("/api/v1/patients", params={"offset": 2**63 - 1}, headers=clinician)
    assert (r.status_code, r.json()["items"]) == (200, [])
    r = app_client.get("/api/v1/patients", params={"offset": 2**63}, headers=clinician)
    assert (r.status_code, r.json()["detail"]) == (422, "offset: Input should be less than or equal to "
                                                        "9223372036854775807")


NUL = "must not contain the NUL character (\\u0000)"  # PostgreSQL cannot store or compare text holding one


def test_text_with_a_nul_character_is_422(app_client: TestClient, clinician, auth_headers, demo_clinic) -> None:
    pid = demo_clinic.patients["P-0001"]
    for field in ("full_name", "notes"):
        r = app_client.post("/api/v1/patients", json=new_patient(**{field: "a\x00b"}), headers=clinician)
        assert (r.status_code, r.json()["detail"]) == (422, f"{field}: {NUL}")
        r = app_client.patch(f"/api/v1/patients/{pid}", json={field: "a\x00b"}, headers=clinician)
        assert (r.status_code, r.json()["detail"]) == (422, f"{field}: {NUL}")
    r = app_client.get("/api/v1/patients", params={"q": "a\x00b"}, headers=clinician)
    assert (r.status_code, r.json()["detail"]) == (422, f"q: {NUL}")
    r = app_client.post(f"/api/v1/patients/{pid}/calibrations", json={"device_id": "a\x00b"},
                        headers=auth_headers(app_client, "therapist"))
    assert (r.status_code, r.json()["detail"]) == (422, f"device_id: {NUL}")
