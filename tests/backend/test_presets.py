"""Presets through the API, on SQLite and PostgreSQL: create, version, list, read, archive, their audit rows,
the refusals (schema bounds, the device's limits, names taken, roles) and a session's choice of preset."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import msgspec
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.bus import DeviceEntry
from backend.db import AuditLog, PresetVersion, PresetVersionIsImmutable
from devices.sim.kinds import nominal_info

VERSION_FIELDS = {"id", "preset_id", "version", "params", "note", "created_by", "created_at"}
PRESET_FIELDS = {"id", "patient_id", "name", "controller", "archived", "created_by", "created_at", "version_count",
                 "latest"}


@pytest.fixture
def clinician(app_client: TestClient, auth_headers) -> dict[str, str]:
    return auth_headers(app_client, "clinician")


@pytest.fixture
def patient_id(demo_clinic) -> int:
    return demo_clinic.patients["P-0001"]


def _create(client: TestClient, headers, patient_id: int, **overrides: Any):
    body: dict[str, Any] = {"name": "Gentle start", "controller": "tpi", "params": {"R_a": 8.0},
                            "note": "first week"}
    body.update(overrides)
    return client.post(f"/api/v1/patients/{patient_id}/presets", json=body, headers=headers)


def _audit(client: TestClient, action: str) -> list[AuditLog]:
    with client.app.state.sessionmaker() as db:
        return list(db.scalars(select(AuditLog).where(AuditLog.action == action).order_by(AuditLog.id)))


def test_create_read_and_the_first_version(app_client: TestClient, clinician, patient_id, demo_clinic) -> None:
    r = _create(app_client, clinician, patient_id)
    assert r.status_code == 201, r.text
    preset = r.json()
    assert set(preset) == PRESET_FIELDS | {"versions"}
    assert {k: preset[k] for k in ("patient_id", "name", "controller", "archived", "created_by", "version_count")} \
        == {"patient_id": patient_id, "name": "Gentle start", "controller": "tpi", "archived": False,
            "created_by": "clinician", "version_count": 1}
    first = preset["latest"]
    assert set(first) == VERSION_FIELDS
    assert (first["version"], first["params"], first["note"], first["preset_id"]) == (1, {"R_a": 8.0},
                                                                                       "first week", preset["id"])
    assert preset["versions"] == [first]
    assert app_client.get(f"/api/v1/presets/{preset['id']}", headers=clinician).json() == preset
    assert app_client.get(f"/api/v1/presets/{preset['id']}/versions/1", headers=clinician).json() == first
    [row] = _audit(app_client, "preset.create")
    assert (row.entity, row.entity_id, row.user_id, row.before) == ("preset", str(preset["id"]),
                                                                   demo_clinic.users["clinician"], None)
    assert row.after == {"patient_id": patient_id, "name": "Gentle start", "controller": "tpi", "version": 1,
                         "params": {"R_a": 8.0}, "note": "first week"}


def test_a_change_appends_a_version_and_keeps_the_old_one(app_client: TestClient, clinician, patient_id) -> None:
    preset = _create(app_client, clinician, patient_id).json()
    r = app_client.post(f"/api/v1/presets/{preset['id']}/versions",
                        json={"params": {"R_a": 10.0, "beta": 0.5}, "note": "more room"}, headers=clinician)
    assert r.status_code == 201, r.text
    second = r.json()
    assert set(second) == VERSION_FIELDS
    assert (second["version"], second["params"], second["note"]) == (2, {"R_a": 10.0, "beta": 0.5}, "more room")
    detail = app_client.get(f"/api/v1/presets/{preset['id']}", headers=clinician).json()
    assert [v["version"] for v in detail["versions"]] == [1, 2]
    assert detail["versions"][0] == preset["latest"]  # version 1 as it was
    assert detail["latest"] == second and detail["version_count"] == 2
    assert app_client.get(f"/api/v1/presets/{preset['id']}/versions", headers=clinician).json() == detail["versions"]
    [row] = _audit(app_client, "preset.version")
    assert (row.entity, row.entity_id) == ("preset", str(preset["id"]))
    assert row.before == {"version": 1, "params": {"R_a": 8.0}}
    assert row.after == {"version": 2, "params": {"R_a": 10.0, "beta": 0.5}, "note": "more room"}
    missing = app_client.get(f"/api/v1/presets/{preset['id']}/versions/3", headers=clinician)
    assert missing.status_code == 404
    assert missing.json()["detail"] == f'Preset {preset["id"]} ("Gentle start") has no version 3 (it has 1 to 2)'


def test_versions_are_never_changed(app_client: TestClient, clinician, patient_id) -> None:
    preset = _create(app_client, clinician, patient_id).json()
    with app_client.app.state.sessionmaker() as db:
        version = db.scalar(select(PresetVersion).where(PresetVersion.preset_id == preset["id"]))
        version.params = {"R_a": 1.0}
        with pytest.raises(PresetVersionIsImmutable):
            db.commit()
        db.rollback()
        db.delete(db.get(PresetVersion, version.id))
        with pytest.raises(PresetVersionIsImmutable):
            db.commit()


def test_list_by_name_with_the_latest_version_filtered_by_controller(app_client: TestClient, clinician,
                                                                     patient_id, demo_clinic, auth_headers) -> None:
    b = _create(app_client, clinician, patient_id, name="B strong").json()
    a = _create(app_client, clinician, patient_id, name="A mapping", controller="stiffness_mapping",
                params={"k_max": 800.0}).json()
    other = _create(app_client, clinician, demo_clinic.patients["P-0002"], name="B strong").json()
    assert other["id"] not in (a["id"], b["id"])  # the same name on another patient is another preset
    app_client.post(f"/api/v1/presets/{b['id']}/versions", json={"params": {"R_a": 12.0}}, headers=clinician)
    r = app_client.get(f"/api/v1/patients/{patient_id}/presets", headers=auth_headers(app_client, "therapist"))
    assert r.status_code == 200
    listed = r.json()
    assert [p["name"] for p in listed] == ["A mapping", "B strong"]
    assert set(listed[1]) == PRESET_FIELDS
    assert (listed[1]["version_count"], listed[1]["latest"]["version"], listed[1]["latest"]["params"]) == \
        (2, 2, {"R_a": 12.0})
    r = app_client.get(f"/api/v1/patients/{patient_id}/presets", params={"controller": "tpi"}, headers=clinician)
    assert [p["id"] for p in r.json()] == [b["id"]]
    r = app_client.get("/api/v1/patients/9999/presets", headers=clinician)
    assert r.status_code == 404 and r.json()["detail"] == "Patient 9999 not found"


def test_archive_hides_the_preset_refuses_new_versions_and_restores(app_client: TestClient, clinician,
                                                                    patient_id) -> None:
    preset = _create(app_client, clinician, patient_id).json()
    url = f"/api/v1/presets/{preset['id']}"
    r = app_client.patch(url, json={"archived": True}, headers=clinician)
    assert r.status_code == 200 and r.json()["archived"] is True
    assert app_client.patch(url, json={"archived": True}, headers=clinician).status_code == 200  # no change
    assert app_client.get(f"/api/v1/patients/{patient_id}/presets", headers=clinician).json() == []
    listed = app_client.get(f"/api/v1/patients/{patient_id}/presets", params={"include_archived": True},
                            headers=clinician).json()
    assert [p["id"] for p in listed] == [preset["id"]]
    refused = app_client.post(f"{url}/versions", json={"params": {}}, headers=clinician)
    assert refused.status_code == 409
    assert refused.json()["detail"] == (f'Preset {preset["id"]} ("Gentle start") is archived; restore it before '
                                        f'changing its parameters')
    taken = _create(app_client, clinician, patient_id)
    assert taken.status_code == 409
    assert taken.json()["detail"] == ('Patient P-0001 already has a preset named "Gentle start" (archived: restore '
                                      'it, or choose another name)')
    assert app_client.patch(url, json={"archived": False}, headers=clinician).json()["archived"] is False
    [archived] = _audit(app_client, "preset.archive")
    assert (archived.entity_id, archived.before, archived.after) == (str(preset["id"]), {"archived": False},
                                                                     {"archived": True})
    [restored] = _audit(app_client, "preset.unarchive")
    assert (restored.before, restored.after) == ({"archived": True}, {"archived": False})
    assert app_client.patch(url, json={"archived": None}, headers=clinician).status_code == 422


def test_a_name_is_taken_once_per_patient(app_client: TestClient, clinician, patient_id) -> None:
    assert _create(app_client, clinician, patient_id).status_code == 201
    r = _create(app_client, clinician, patient_id, name="  Gentle start ")  # the name is trimmed
    assert r.status_code == 409
    assert r.json()["detail"] == 'Patient P-0001 already has a preset named "Gentle start"'
    assert len(_audit(app_client, "preset.create")) == 1


def _refusal(response) -> tuple[str, list[dict[str, str]]]:
    assert response.status_code == 422, response.text
    body = response.json()
    return body["detail"], body["errors"]


def test_a_parameter_outside_the_schema_is_refused_naming_it_and_its_bound(app_client: TestClient, clinician,
                                                                          patient_id) -> None:
    detail, errors = _refusal(_create(app_client, clinician, patient_id, params={"R_a": 500}))
    assert detail == "params.R_a: R_a = 500 is above its maximum 30 (deg)"
    assert errors == [{"field": "params.R_a", "message": "R_a = 500 is above its maximum 30 (deg)",
                       "type": "value_error"}]
    detail, _ = _refusal(_create(app_client, clinician, patient_id, params={"stiffness": 3}))
    assert detail == "params.stiffness: unknown parameter 'stiffness' for controller 'tpi'"
    detail, _ = _refusal(_create(app_client, clinician, patient_id, controller="nope"))
    assert detail == ("controller: Unknown controller 'nope'; available: prescribed_performance, "
                      "stiffness_mapping, tpi")
    preset = _create(app_client, clinician, patient_id).json()
    detail, _ = _refusal(app_client.post(f"/api/v1/presets/{preset['id']}/versions", json={"params": {"R_a": 0}},
                                         headers=clinician))
    assert detail == "params.R_a: R_a = 0 is below its minimum 0.1 (deg)"
    assert app_client.get(f"/api/v1/presets/{preset['id']}", headers=clinician).json()["version_count"] == 1
    assert _audit(app_client, "preset.version") == []


def test_a_parameter_beyond_the_nominal_device_is_refused(app_client: TestClient, clinician, patient_id) -> None:
    # within the schema (k_max ≤ 500) but above the PVSED's stiffness range
    detail, errors = _refusal(_create(app_client, clinician, patient_id, params={"k_max": 400}))
    assert detail == "params.k_max: k_max = 400 is above the device's maximum stiffness 119.49 (N·m/rad)"
    assert errors[0]["field"] == "params.k_max"
    detail, _ = _refusal(_create(app_client, clinician, patient_id, params={"sigma_min": 10}))
    assert detail == "params.sigma_min: sigma_min = 10 is below the device's minimum stiffness 16.95 (N·m/rad)"
    detail, _ = _refusal(_create(app_client, clinician, patient_id, controller="stiffness_mapping",
                                 params={"torque_max_1": 20}))
    assert detail == "params.torque_max_1: torque_max_1 = 20 is above the device's torque limit 12 (N·m) of shoulder"
    preset = _create(app_client, clinician, patient_id, name="PPC", controller="prescribed_performance",
                     params={"torque_max_2": 20}).json()  # at the limit: accepted
    detail, _ = _refusal(app_client.post(f"/api/v1/presets/{preset['id']}/versions",
                                         json={"params": {"torque_max_2": 20.5}}, headers=clinician))
    assert detail == "params.torque_max_2: torque_max_2 = 20.5 is above the device's torque limit 20 (N·m) of elbow"


def _bus(*infos, online: bool = True) -> SimpleNamespace:
    """A stand-in for the bus bridge: devices as the bridge lists them (no process, no Zenoh)."""
    return SimpleNamespace(devices={i.device_id: DeviceEntry(i.device_id, online=online, info=i) for i in infos},
                           device_info=lambda device_id, timeout: None)


def test_an_online_device_of_the_kind_has_the_last_word(app_client: TestClient, clinician, patient_id) -> None:
    softer = msgspec.structs.replace(nominal_info("pvsed"), device_id="pvsed-7", stiffness_max=[80.0])
    app_client.app.state.bus = _bus(softer)
    detail, _ = _refusal(_create(app_client, clinician, patient_id, params={"k_max": 100}))
    assert detail == "params.k_max: k_max = 100 is above the device's maximum stiffness 80 (N·m/rad)"
    app_client.app.state.bus = _bus(softer, online=False)  # offline: the nominal limits again
    assert _create(app_client, clinician, patient_id, params={"k_max": 100}).status_code == 201


def test_roles(app_client: TestClient, clinician, patient_id, auth_headers) -> None:
    therapist = auth_headers(app_client, "therapist")
    r = _create(app_client, therapist, patient_id)
    assert r.status_code == 403 and r.json()["detail"] == "Your role (therapist) may not do this"
    admin = auth_headers(app_client, "admin")
    preset = _create(app_client, admin, patient_id).json()
    assert preset["created_by"] == "admin"
    for method, url, body in [("POST", f"/api/v1/presets/{preset['id']}/versions", {"params": {}}),
                              ("PATCH", f"/api/v1/presets/{preset['id']}", {"archived": True})]:
        r = app_client.request(method, url, json=body, headers=therapist)
        assert r.status_code == 403 and r.json()["detail"] == "Your role (therapist) may not do this"
        assert app_client.request(method, url, json=body, headers=clinician).status_code in (200, 201)
    assert app_client.get(f"/api/v1/presets/{preset['id']}", headers=therapist).status_code == 200
    assert app_client.get(f"/api/v1/presets/{preset['id']}").status_code == 401
    r = app_client.get("/api/v1/presets/999", headers=therapist)
    assert r.status_code == 404 and r.json()["detail"] == "Preset 999 not found"


# --- a session's preset (the checks before any device is asked; a session run from a preset:
# tests/backend/sessions/test_session_flow.py) ------------------------------------------------------------


def _start(client: TestClient, headers, **body: Any):
    return client.post("/api/v1/sessions", json={"device_id": "pvsed-1", "controller": "tpi", **body},
                       headers=headers)


def test_a_session_refuses_another_patients_or_controllers_preset(app_client: TestClient, clinician,
                                                                  patient_id, demo_clinic) -> None:
    app_client.app.state.bus = _bus()  # no device at all: the preset is refused before the device is looked for
    preset = _create(app_client, clinician, patient_id).json()
    mapping = _create(app_client, clinician, patient_id, name="Mapping", controller="stiffness_mapping",
                      params={}).json()
    other_patient = demo_clinic.patients["P-0002"]
    detail, errors = _refusal(_start(app_client, clinician, patient_id=other_patient, preset_id=preset["id"]))
    assert detail == f'preset_id: Preset {preset["id"]} ("Gentle start") belongs to patient P-0001, not to P-0002'
    assert errors[0]["field"] == "preset_id"
    detail, _ = _refusal(_start(app_client, clinician, patient_id=patient_id,
                                preset_version_id=mapping["latest"]["id"]))
    assert detail == (f'preset_version_id: Preset {mapping["id"]} ("Mapping") is for controller stiffness_mapping, '
                      f'not tpi')
    detail, _ = _refusal(_start(app_client, clinician, patient_id=patient_id, preset_id=preset["id"],
                                preset_version_id=preset["latest"]["id"]))
    assert detail == "give preset_id (its newest version) or preset_version_id, not both"
    detail, _ = _refusal(_start(app_client, clinician, patient_id=patient_id, preset_id=preset["id"],
                                params={"R_a": 31}))  # the overrides are checked on top of the preset's
    assert detail == "params.R_a: R_a = 31 is above its maximum 30 (deg)"
    r = _start(app_client, clinician, patient_id=patient_id, preset_id=999)
    assert r.status_code == 404 and r.json()["detail"] == "Preset 999 not found"
    r = _start(app_client, clinician, patient_id=patient_id, preset_version_id=999)
    assert r.status_code == 404 and r.json()["detail"] == "Preset version 999 not found"
    r = _start(app_client, clinician, patient_id=patient_id, preset_id=preset["id"])
    assert r.status_code == 404 and "Device pvsed-1 is not known" in r.json()["detail"]  # the preset passed
    app_client.patch(f"/api/v1/presets/{preset['id']}", json={"archived": True}, headers=clinician)
    r = _start(app_client, clinician, patient_id=patient_id, preset_id=preset["id"])
    assert r.status_code == 409
    assert r.json()["detail"] == (f'Preset {preset["id"]} ("Gentle start") is archived; a clinician may restore '
                                  f'it, or choose another preset')
