"""A preset's page in a real browser: its versions with what each changed, a new version (refused values shown
at their field, then a valid one), archive and restore, and the read-only view of a therapist."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

from benchmarks.stack import Stack
from tests.e2e.helpers import sign_in, wait_for

pytestmark = pytest.mark.e2e

SHOTS = Path("/tmp/presets-shots")


def _shot(page, tmp_path: Path, name: str) -> None:
    """A full-page picture in the test's folder, copied to /tmp/presets-shots for a look."""
    path = tmp_path / name
    page.evaluate("document.activeElement && document.activeElement.blur()")
    page.screenshot(path=str(path), full_page=True)
    SHOTS.mkdir(exist_ok=True)
    shutil.copy(path, SHOTS / name)


def _patient_id(stack: Stack, code: str) -> int:
    with stack.client("clinician") as client:
        items = client.get("/api/v1/patients", params={"q": code}).json()["items"]
    return next(p["id"] for p in items if p["code"] == code)


def _create_preset(stack: Stack, patient_id: int, name: str, params: dict, note: str) -> dict:
    with stack.client("clinician") as client:
        response = client.post(f"/api/v1/patients/{patient_id}/presets",
                               json={"name": name, "controller": "tpi", "params": params, "note": note})
    assert response.status_code == 201, response.text
    return response.json()


def _field_error(page, param: str):
    """The error slot of a parameter's field (next to its input)."""
    return page.locator(".field", has=page.get_by_test_id(f"param-{param}")).locator(".field-error")


def _picker_after_load(page, stack: Stack, patient_id: int, keep: str):
    """The new-session page's preset picker for the patient on pvsed-1 (TPI), once it lists ``keep``."""
    page.goto(f"{stack.url}/sessions/new?patient_id={patient_id}")
    device = page.get_by_test_id("new-session-device")
    wait_for(lambda: "pvsed-1" in device.inner_text(), 10, "the simulator in the device list")
    device.select_option("pvsed-1")
    picker = page.get_by_test_id("new-session-preset")
    wait_for(lambda: keep in picker.inner_text(), 10, f"the preset {keep!r} in the picker")
    return picker


def test_a_clinician_adds_a_version_sees_the_change_archives_and_restores(stack: Stack, page, tmp_path):
    patient_id = _patient_id(stack, "P-0001")
    tag = time.monotonic_ns() % 100000
    name, other = f"Versions {tag}", f"Other {tag}"
    preset = _create_preset(stack, patient_id, name, {"R_a": 7.0}, "first week")
    _create_preset(stack, patient_id, other, {}, "")

    sign_in(stack, page, "clinician", without_3d_view=True)
    page.goto(f"{stack.url}/patients/{patient_id}")
    page.get_by_test_id(f"preset-link-{preset['id']}").click()
    page.wait_for_url(f"**/presets/{preset['id']}", timeout=10_000)
    assert page.get_by_test_id("preset-status").inner_text() == "active"
    v1 = page.get_by_test_id("preset-version-1")
    v1.wait_for(timeout=10_000)
    assert "first week" in v1.inner_text() and "5° → 7°" in v1.inner_text().replace("\n", " ").replace("\t", " ")

    # the form is the new-session page's, filled with the newest version
    page.get_by_test_id("preset-new-version").locator("summary").first.click()
    assert page.get_by_test_id("param-R_a").input_value() == "7"
    page.get_by_test_id("param-group-advanced").locator("summary").click()
    k_max = page.get_by_test_id("param-k_max")
    save = page.get_by_test_id("preset-version-save")

    # above the schema's bound: refused in the browser, at the field
    k_max.fill("600")
    save.click()
    wait_for(lambda: "at most 500" in _field_error(page, "k_max").inner_text(), 5, "the form's refusal at k_max")
    assert k_max.get_attribute("aria-invalid") == "true"
    assert "Not saved" in page.get_by_test_id("preset-version-msg").inner_text()

    # within the schema, above the device's stiffness: the server's 422, at the field
    k_max.fill("400")
    save.click()
    error = _field_error(page, "k_max")
    wait_for(lambda: "maximum stiffness" in error.inner_text(), 10, "the server's refusal at k_max")
    assert "k_max = 400" in error.inner_text() and "N·m/rad" in error.inner_text()
    assert "server refused" in page.get_by_test_id("preset-version-msg").inner_text()
    _shot(page, tmp_path, "preset-version-refused.png")
    with stack.client("clinician") as client:
        assert client.get(f"/api/v1/presets/{preset['id']}").json()["version_count"] == 1

    # a valid version: the history shows what it changed, old → new with units
    k_max.fill("100")
    page.get_by_test_id("param-R_a").fill("9")
    page.get_by_test_id("preset-version-note-input").fill("stiffer cap, wider region")
    save.click()
    v2 = page.get_by_test_id("preset-version-2")
    v2.wait_for(timeout=10_000)
    assert "Saved as version 2" in page.get_by_test_id("preset-msg").inner_text()
    changes = v2.get_by_test_id("preset-version-changes").inner_text().replace("\t", " ")
    assert "7° → 9°" in changes and "119.49 N·m/rad → 100 N·m/rad" in changes
    assert len(v2.get_by_test_id("preset-version-changes").locator("tbody tr").all()) == 2
    assert "stiffer cap" in v2.inner_text() and "clinician" in v2.inner_text()
    assert "No session has run this version yet." in v2.inner_text()
    _shot(page, tmp_path, "preset-versions.png")

    # archive (asked first): gone from the new-session picker and the patient's list
    page.get_by_test_id("preset-archive").click()
    page.get_by_test_id("preset-archive-confirm").click()
    wait_for(lambda: page.get_by_test_id("preset-status").inner_text() == "archived", 10, "the preset archived")
    assert page.get_by_test_id("preset-new-version").count() == 0
    picker = _picker_after_load(page, stack, patient_id, other)
    assert name not in picker.inner_text()
    _shot(page, tmp_path, "new-session-picker-after-archive.png")

    page.goto(f"{stack.url}/patients/{patient_id}")
    table = page.get_by_test_id("presets-table")
    table.locator("tbody tr", has_text=other).wait_for(timeout=10_000)
    assert name not in table.inner_text()
    page.get_by_test_id("presets-show-archived").check()
    row = table.locator("tbody tr", has_text=name)
    row.wait_for(timeout=10_000)
    assert "archived" in row.inner_text()
    page.get_by_test_id("presets").scroll_into_view_if_needed()
    _shot(page, tmp_path, "patient-presets-archived.png")

    # restore: offered again
    row.get_by_role("link", name=name).click()
    page.get_by_test_id("preset-archive").click()
    page.get_by_test_id("preset-archive-confirm").click()
    wait_for(lambda: page.get_by_test_id("preset-status").inner_text() == "active", 10, "the preset restored")
    picker = _picker_after_load(page, stack, patient_id, other)
    wait_for(lambda: f"{name} — v2" in picker.inner_text(), 5, "the restored preset in the picker")


def test_a_therapist_reads_the_history_without_the_edit_controls(stack: Stack, page, tmp_path):
    patient_id = _patient_id(stack, "P-0001")
    preset = _create_preset(stack, patient_id, f"Read only {time.monotonic_ns() % 100000}", {"R_a": 6.0}, "")
    with stack.client("clinician") as client:
        assert client.post(f"/api/v1/presets/{preset['id']}/versions", json={"params": {"R_a": 8.0}}).status_code == 201
        # a session that ran version 1
        started = client.post("/api/v1/sessions", json={
            "patient_id": patient_id, "device_id": "pvsed-1", "controller": "tpi", "params": {},
            "preset_version_id": preset["latest"]["id"]})
        assert started.status_code == 201, started.text
        session_id = started.json()["id"]
        assert client.post(f"/api/v1/sessions/{session_id}/stop").status_code == 200

    sign_in(stack, page, "therapist", without_3d_view=True)
    page.goto(f"{stack.url}/presets/{preset['id']}")
    page.get_by_test_id("preset-version-2").wait_for(timeout=10_000)
    assert "6° → 8°" in page.get_by_test_id("preset-version-2").inner_text().replace("\t", " ")
    ran = page.get_by_test_id("preset-version-1").get_by_test_id("preset-version-sessions")
    assert f"#{session_id}" in ran.inner_text() and "stopped" in ran.inner_text()
    assert "No session has run" in page.get_by_test_id("preset-version-2").inner_text()
    assert page.get_by_test_id("preset-read-only").is_visible()
    assert page.get_by_test_id("preset-archive").count() == 0
    assert page.get_by_test_id("preset-new-version").count() == 0
    _shot(page, tmp_path, "preset-therapist.png")
