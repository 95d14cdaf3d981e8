"""The clinic's register of devices, without the bus (tests/backend/sessions see it merged with the bus)."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

NEW = {"device_id": "pvsed-7", "kind": "pvsed", "name": "Elbow exoskeleton", "location": "Room 2",
       "serial_number": "PV-0007", "notes": "bought 2026"}


def test_the_demo_devices_are_registered_and_offline_without_a_bus(app_client: TestClient, auth_headers,
                                                                    demo_clinic) -> None:
    r = app_client.get("/api/v1/devices", headers=auth_headers(app_client, "therapist"))
    assert r.status_code == 200
    assert [(d["device_id"], d["kind"], d["registered"], d["online"], d["status"]) for d in r.json()] == [
        ("cable-arm-1", "cable_arm", True, False, "offline"),
        ("end-effector-1", "end_effector", True, False, "offline"),
        ("pvsed-1", "pvsed", True, False, "offline"),
    ]


def test_admin_registers_edits_and_retires_a_device(app_client: TestClient, auth_headers, demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    r = app_client.post("/api/v1/devices", json=NEW, headers=admin)
    assert r.status_code == 201
    assert r.json() == {**NEW, "registered": True, "retired": False, "online": False, "status": "offline",
                        "runtime_online": False, "info": None}
    r = app_client.post("/api/v1/devices", json=NEW, headers=admin)
    assert (r.status_code, r.json()) == (409, {"detail": "Device pvsed-7 is already registered"})
    r = app_client.patch("/api/v1/devices/pvsed-7", json={"location": "Room 3"}, headers=admin)
    assert r.status_code == 200 and r.json()["location"] == "Room 3"
    r = app_client.patch("/api/v1/devices/pvsed-7", json={"retired": True}, headers=admin)
    assert r.json()["retired"] is True
    listed = [d["device_id"] for d in app_client.get("/api/v1/devices", headers=admin).json()]
    assert "pvsed-7" not in listed  # retired devices are hidden unless asked for
    listed = app_client.get("/api/v1/devices", params={"include_retired": True}, headers=admin).json()
    assert next(d for d in listed if d["device_id"] == "pvsed-7")["retired"] is True
    assert app_client.get("/api/v1/devices/pvsed-7", headers=admin).json()["location"] == "Room 3"
    audit = app_client.get("/api/v1/audit", params={"entity": "device", "entity_id": "pvsed-7"},
                           headers=admin).json()["items"]
    assert [(a["action"], a["before"], a["after"]) for a in audit] == [
        ("device.retire", {"retired": False}, {"retired": True}),
        ("device.update", {"location": "Room 2"}, {"location": "Room 3"}),
        ("device.register", None, {"kind": "pvsed", "name": "Elbow exoskeleton", "location": "Room 2",
                                   "serial_number": "PV-0007", "notes": "bought 2026", "retired": False}),
    ]


def test_unknown_devices_are_404_with_what_to_do(app_client: TestClient, auth_headers, demo_clinic) -> None:
    admin = auth_headers(app_client, "admin")
    r = app_client.get("/api/v1/devices/nope-1", headers=admin)
    assert (r.status_code, r.json()["detail"]) == (404, "Device nope-1 is not known: it is not registered and no "
                                                        "device node with that id has joined the bus")
    r = app_client.patch("/api/v1/devices/nope-1", json={"name": "x"}, headers=admin)
    assert (r.status_code, r.json()["detail"]) == (404, "Device nope-1 is not registered; register it first "
                                                        "(POST /api/v1/devices)")


@pytest.mark.parametrize("role", ["clinician", "therapist"])
def test_only_admins_manage_the_register(app_client: TestClient, auth_headers, demo_clinic, role: str) -> None:
    headers = auth_headers(app_client, role)
    r = app_client.post("/api/v1/devices", json=NEW, headers=headers)
    assert (r.status_code, r.json()["detail"]) == (403, f"Your role ({role}) may not do this")
    r = app_client.patch("/api/v1/devices/pvsed-1", json={"retired": True}, headers=headers)
    assert r.status_code == 403


@pytest.mark.parametrize("change,detail", [
    ({"device_id": "pvsed/1"}, "device_id: String should match pattern '^[A-Za-z0-9_\\-.]{1,64}$'"),
    ({"kind": "Elbow Exo"}, "kind: String should match pattern '^[a-z][a-z0-9_]*$'"),
    ({"name": "x" * 201}, "name: String should have at most 200 characters"),
    ({"colour": "red"}, "colour: Extra inputs are not permitted"),
])
def test_bad_registrations_are_422_naming_the_field(app_client: TestClient, auth_headers, demo_clinic, change,
                                                    detail) -> None:
    r = app_client.post("/api/v1/devices", json={**NEW, **change}, headers=auth_headers(app_client, "admin"))
    assert (r.status_code, r.json()["detail"]) == (422, detail)


def test_a_null_update_is_refused(app_client: TestClient, auth_headers, demo_clinic) -> None:
    r = app_client.patch("/api/v1/devices/pvsed-1", json={"retired": None}, headers=auth_headers(app_client, "admin"))
    assert (r.status_code, r.json()["detail"]) == (422, "retired may not be null")
