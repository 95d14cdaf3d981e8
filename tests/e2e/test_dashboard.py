"""The dashboard in a real browser: sign in, start a session on the simulator, watch it, stop it, find it."""

from __future__ import annotations

import math
import re
import time

import pytest

from benchmarks.stack import Stack
from tests.e2e.helpers import sign_in, wait_for

pytestmark = pytest.mark.e2e


def _samples(page) -> int:
    return page.evaluate("window.__rehab ? window.__rehab.samplesReceived : 0")



def test_a_wrong_password_is_refused_with_a_message(stack: Stack, page):
    page.goto(f"{stack.url}/login")
    page.get_by_test_id("login-username").fill("therapist")
    page.get_by_test_id("login-password").fill("not-the-password")
    page.get_by_test_id("login-submit").click()
    page.get_by_text("Incorrect username or password").wait_for(timeout=5000)
    assert page.url.endswith("/login")


def test_sign_in_start_watch_stop_and_find_the_session(stack: Stack, page, tmp_path):
    sign_in(stack, page)
    page.get_by_test_id("patients-table").get_by_text("P-0001").wait_for()

    page.goto(f"{stack.url}/sessions/new")
    page.get_by_test_id("new-session-patient").select_option(index=1)
    device = page.get_by_test_id("new-session-device")
    wait_for(lambda: "pvsed-1" in device.inner_text(), 10, "the simulator in the device list")
    assert page.get_by_test_id("supervision-remote").is_checked()  # the safe default
    page.get_by_test_id("supervision-local").check()
    page.get_by_test_id("start-session").click()
    page.wait_for_url(re.compile(r"/sessions/\d+$"), timeout=10_000)
    session_url = page.url
    assert page.get_by_test_id("session-supervision").inner_text() == "therapist at the device"

    # the plots change: live samples keep arriving and the charts are drawn
    page.get_by_test_id("chart-angles").locator("canvas").first.wait_for(timeout=10_000)
    wait_for(lambda: _samples(page) > 200, 10, "live samples")
    first = _samples(page)
    time.sleep(1.0)
    assert _samples(page) > first + 200, "live stream stalled"
    assert page.get_by_test_id("session-status").inner_text().strip().lower() == "running"
    assert page.get_by_test_id("current-mode").inner_text().strip()

    # the 3D view changes: the viser client connects through the proxy and the arm moves
    frame = page.get_by_test_id("viewer-frame")
    frame.wait_for(timeout=10_000)
    viewer = page.frame_locator('[data-testid="viewer-frame"]')
    viewer.locator("canvas").first.wait_for(timeout=20_000)
    time.sleep(2.0)
    shot_a = frame.screenshot()
    time.sleep(1.0)
    shot_b = frame.screenshot()
    (tmp_path / "viewer-a.png").write_bytes(shot_a)
    assert shot_a != shot_b, "the 3D view did not change over one second"

    # the TPI law's charts and readouts, on the canonical column names (devices/protocol/columns.py); checked once
    # the 3D view has loaded, whose start-up (software WebGL) can hold the page's main thread for seconds
    assert page.locator('.session-charts[data-layout="tpi"]').count() == 1
    for chart in ("chart-angles", "chart-stiffness", "chart-tpi", "chart-emg"):
        page.get_by_test_id(chart).locator("canvas").first.wait_for(timeout=15_000)
    wait_for(lambda: re.fullmatch(r"-?\d+\.\d°", page.get_by_test_id("readout-q_0").inner_text().strip()), 15,
              "the elbow angle readout in degrees")
    texts = {r: page.get_by_test_id(r).inner_text().strip() for r in
             ("readout-q_ref_0", "readout-q_0", "readout-stiffness_measured_0", "readout-tpi", "readout-tau_h_0")}
    assert not any("NaN" in t or "undefined" in t for t in texts.values()), texts
    assert re.fullmatch(r"\d\.\d\d", texts["readout-tpi"]), texts
    # the legend of the angle chart shows the newest values in degrees, not gaps everywhere
    legend = page.get_by_test_id("chart-angles").locator(".u-legend").inner_text()
    assert "°" in legend and "NaN" not in legend, legend
    time.sleep(1.0)  # let a few more redraws fill the window before the picture
    page.screenshot(path=str(tmp_path / "live-session.png"), full_page=True)

    page.get_by_test_id("stop-session").click()
    wait_for(lambda: page.get_by_test_id("session-status").inner_text().strip().lower() == "stopped", 10,
              "the stopped status")
    # the review shows the recording with the same charts
    page.locator('.session-charts[data-layout="tpi"]').get_by_test_id("chart-tpi").locator("canvas").wait_for(
        timeout=15_000)
    # its summary: the numbers of the TPI paper's Table I for this session, angles in degrees
    summary = page.get_by_test_id("session-summary-table")
    summary.wait_for(timeout=15_000)
    assert "Mean tracking error" in summary.inner_text() and "°" in summary.inner_text()
    assert "N·m/rad" in summary.inner_text() and "Share in patient-in-charge" in summary.inner_text()
    page.screenshot(path=str(tmp_path / "review.png"), full_page=True)
    # the 3D replay: the slider's End key shows the elbow's recorded state at the end (the viser client's
    # three.js object of the forearm, window.__viserMutable; the readout is that sample's angle)
    replay = page.get_by_test_id("replay")
    replay.wait_for(timeout=10_000)
    viewer_frame = page.get_by_test_id("viewer-frame").element_handle(timeout=20_000).content_frame()
    forearm = """() => { const r = window.__viserMutable && window.__viserMutable.nodeRefFromName["/arm/affected_forearm"];
                        return r ? [r.quaternion.w, r.quaternion.x, r.quaternion.y, r.quaternion.z] : null; }"""
    wait_for(lambda: replay.get_attribute("data-ready") == "true" and viewer_frame.evaluate(forearm), 40,
              "the replay's first frame")
    at_start = viewer_frame.evaluate(forearm)
    slider = page.get_by_test_id("replay-slider")
    slider.focus()
    page.keyboard.press("End")
    wait_for(lambda: replay.get_attribute("data-shown-t") == slider.get_attribute("max"), 10, "the end of the replay")
    wait_for(lambda: viewer_frame.evaluate(forearm) != at_start, 5, "the forearm at the end of the recording")
    theta = math.radians(float(page.get_by_test_id("replay-q_0").inner_text().rstrip("°")))
    w, _, y, _ = viewer_frame.evaluate(forearm)  # about +y by π − θ (backend.viewer.scene.forearm_pose)
    assert math.pi - 2 * math.atan2(y, w) == pytest.approx(theta, abs=2e-3)
    page.get_by_test_id("viewer-frame").screenshot(path=str(tmp_path / "replay-elbow.png"), timeout=60_000)
    # and exports it: the canonical recording, downloaded with the signed-in user's token
    with page.expect_download(timeout=15_000) as download:
        page.get_by_test_id("session-export").click()
    saved = tmp_path / download.value.suggested_filename
    download.value.save_as(saved)
    assert saved.name.startswith("session-") and saved.suffix == ".csv"
    lines = saved.read_text().splitlines()
    assert "# controller: tpi" in lines and len([line for line in lines if not line.startswith("#")]) > 500

    page.goto(f"{stack.url}/sessions")
    table = page.get_by_test_id("sessions-table")
    session_id = session_url.rstrip("/").rsplit("/", 1)[-1]
    table.get_by_role("link", name=f"#{session_id}").or_(table.get_by_text(f"#{session_id}")).first.wait_for(
        timeout=10_000)


def test_a_therapist_runs_an_mvc_trial_from_the_patient_page(stack: Stack, page, tmp_path):
    sign_in(stack, page)
    page.get_by_test_id("patients-table").get_by_text("P-0001").click()
    section = page.get_by_test_id("calibration")
    section.wait_for(timeout=10_000)
    device = page.get_by_test_id("calibration-device")
    wait_for(lambda: "pvsed-1 (biceps, triceps)" in device.inner_text(), 10, "the device with its sEMG channels")
    page.get_by_test_id("calibration-duration").fill("2")
    page.get_by_test_id("calibration-run").click()
    # the effort, live: one meter per channel moves with its envelope while the patient contracts
    biceps = page.get_by_test_id("effort-biceps")
    wait_for(lambda: biceps.count() and float(biceps.evaluate("m => m.value")) > 0, 5, "the live biceps envelope")
    assert "mV" in page.get_by_test_id("calibration-live").inner_text()
    status = page.get_by_test_id("calibration-status")
    wait_for(lambda: status.inner_text().startswith("Calibrated: biceps"), 15, "the trial's result")
    assert "The next session on pvsed-1 uses it." in status.inner_text()
    rows = page.get_by_test_id("calibrations-table").locator("tbody tr")
    wait_for(lambda: rows.count() >= 1 and "mV" in rows.first.inner_text(), 5, "the trial in the list")
    section.screenshot(path=str(tmp_path / "calibration.png"))


def test_a_clinician_saves_a_preset_and_starts_a_session_from_it(stack: Stack, page, tmp_path):
    sign_in(stack, page, "clinician", without_3d_view=True)
    page.goto(f"{stack.url}/sessions/new")
    page.get_by_test_id("new-session-patient").select_option(label="P-0001 — Demo Patient Anna")
    device = page.get_by_test_id("new-session-device")
    wait_for(lambda: "pvsed-1" in device.inner_text(), 10, "the simulator in the device list")
    device.select_option("pvsed-1")
    picker = page.get_by_test_id("new-session-preset")
    wait_for(lambda: "no preset" in picker.inner_text(), 5, "the empty preset picker")
    page.get_by_test_id("param-R_a").fill("7")
    page.get_by_test_id("preset-save-box").locator("summary").click()
    name = f"Week {time.monotonic_ns() % 100000}"
    page.get_by_test_id("preset-save-name").fill(name)
    page.get_by_test_id("preset-save-note").fill("wider active region")
    page.get_by_test_id("preset-save").click()
    wait_for(lambda: picker.evaluate("s => s.selectedOptions[0]?.text") == f"{name} — v1", 5, "the new preset chosen")
    assert "version 1" in page.get_by_test_id("new-session-preset-info").inner_text()
    # choosing no preset and then the preset again fills the form with its values
    page.get_by_test_id("param-R_a").fill("9")
    picker.select_option(index=0)
    picker.select_option(label=f"{name} — v1")
    assert page.get_by_test_id("param-R_a").input_value() == "7"
    page.get_by_test_id("param-R_p").fill("12")  # a change on top of the preset
    # the input loses the focus before the full-page picture: with it focused, headless Chromium scrolled the
    # page on the click's mousedown after the picture, and the click missed the button
    page.evaluate("document.activeElement.blur()")
    page.screenshot(path=str(tmp_path / "new-session-preset.png"), full_page=True)
    page.get_by_test_id("start-session").click()
    page.wait_for_url(re.compile(r"/sessions/\d+$"), timeout=10_000)
    session_id = int(page.url.rstrip("/").rsplit("/", 1)[-1])
    with stack.client("clinician") as client:
        session = client.get(f"/api/v1/sessions/{session_id}").json()
        preset = client.get(f"/api/v1/presets/{session['preset_id']}").json()
        assert preset["name"] == name and session["preset_version"] == 1
        assert session["preset_version_id"] == preset["latest"]["id"]
        assert session["params"] == {"R_a": 7.0, "R_p": 12.0}
        assert client.post(f"/api/v1/sessions/{session_id}/stop").status_code == 200
    # the patient page lists it with its version count
    page.goto(f"{stack.url}/patients/{session['patient_id']}")
    row = page.get_by_test_id("presets-table").locator("tbody tr", has_text=name)
    row.wait_for(timeout=10_000)
    assert "tpi" in row.inner_text() and "wider active region" in row.inner_text()
    page.get_by_test_id("presets").screenshot(path=str(tmp_path / "patient-presets.png"))
