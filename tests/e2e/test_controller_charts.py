"""The 2-DOF laws in the browser: the session page draws each law's own charts, live and in review, from the
canonical recording columns; the new-session form sets their per-axis (x, y) parameters."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from benchmarks.stack import Stack
from tests.e2e.helpers import choose_patient_and_device, sign_in, wait_for

pytestmark = pytest.mark.e2e

# controller → (device, chart test ids, readout test ids, the first readout's format) as frontend/src/layouts.ts
# defines them
CASES = {
    "stiffness_mapping": (
        "end-effector-1",
        ("chart-angles", "chart-stiffness", "chart-share", "chart-force", "chart-emg"),
        ("readout-q_0", "readout-q_1", "readout-stiffness_0", "readout-stiffness_1", "readout-share",
         "readout-force_x", "readout-force_y"),
        r"-?\d+\.\d°",  # shoulder angle in degrees
    ),
    "prescribed_performance": (
        "cable-arm-1",
        ("chart-error-x", "chart-error-y", "chart-jsi", "chart-stiffness", "chart-angles", "chart-emg"),
        ("readout-err_0", "readout-err_1", "readout-bound_0", "readout-bound_1", "readout-jsi_0",
         "readout-stiffness_0", "readout-stiffness_1", "readout-tank"),
        r"-?\d+\.\d mm",  # handle error in millimetres
    ),
}


@pytest.mark.parametrize("controller", list(CASES))
def test_a_2dof_session_shows_its_controllers_charts(stack_2dof: Stack, page, controller: str):
    device, charts, readouts, first_format = CASES[controller]
    with stack_2dof.client() as client:
        patient = client.get("/api/v1/patients").json()["items"][0]["id"]
        response = client.post("/api/v1/sessions", json={"patient_id": patient, "device_id": device,
                                                         "controller": controller, "params": {}})
        assert response.status_code == 201, response.text
        session = response.json()["id"]
    try:
        sign_in(stack_2dof, page, without_3d_view=True)
        page.goto(f"{stack_2dof.url}/sessions/{session}")
        page.locator(f'.session-charts[data-layout="{controller}"]').wait_for(timeout=10_000)
        for chart in charts:
            page.get_by_test_id(chart).locator("canvas").first.wait_for(timeout=10_000)
        wait_for(lambda: page.evaluate("window.__rehab.samplesReceived") > 100, 15, "live samples")
        first = readouts[0]
        wait_for(lambda: page.get_by_test_id(first).inner_text().strip() != "—", 10, f"a value in {first}")
        texts = {r: page.get_by_test_id(r).inner_text().strip() for r in readouts}
        assert not any("NaN" in t or "undefined" in t for t in texts.values()), texts
        assert re.fullmatch(first_format, texts[first]), texts
        legend = page.get_by_test_id("chart-angles").locator(".u-legend").inner_text()
        assert "shoulder" in legend and "elbow" in legend and "°" in legend and "NaN" not in legend, legend
    finally:
        with stack_2dof.client() as client:
            assert client.post(f"/api/v1/sessions/{session}/stop").status_code == 200

    # the recording reviewed with the same charts
    page.goto(f"{stack_2dof.url}/sessions/{session}")
    wait_for(lambda: page.get_by_test_id("session-status").inner_text().strip().lower() == "stopped", 10,
              "the stopped status")
    page.locator(f'.session-charts[data-layout="{controller}"]').wait_for(timeout=10_000)
    for chart in charts:
        page.get_by_test_id(chart).locator("canvas").first.wait_for(timeout=10_000)


def test_the_new_session_form_sets_a_per_axis_pair(stack_2dof: Stack, page, tmp_path: Path):
    """PPC's K_d = diag(x, y): two inputs with the schema's defaults; an out-of-range axis is refused before
    anything is sent, naming the axis; the server's own refusal lands next to the field; a valid pair is sent
    (alone: only what changed) as a 2-element list and recorded with the session."""
    posted: list[dict] = []
    page.on("request", lambda r: posted.append(r.post_data_json)
            if r.method == "POST" and r.url.endswith("/api/v1/sessions") else None)
    sign_in(stack_2dof, page, without_3d_view=True)
    page.goto(f"{stack_2dof.url}/sessions/new")
    choose_patient_and_device(page, "cable-arm-1", "the cable arm")

    controller = page.get_by_test_id("new-session-controller")
    offered = controller.locator("option").evaluate_all("options => options.map(o => o.value)")
    assert offered == ["prescribed_performance"], offered  # the only law for a cable_arm
    assert controller.input_value() == "prescribed_performance"

    group = page.get_by_test_id("param-group-advanced")
    group.locator("summary").click()  # the tuning group is collapsed by default
    k_d = page.get_by_test_id("param-K_d")
    k_d.wait_for()
    x, y = page.get_by_test_id("param-K_d-x"), page.get_by_test_id("param-K_d-y")
    assert (x.input_value(), y.input_value()) == ("35", "10")  # the schema's default diag(35, 10)
    assert k_d.locator(".pair-axis label").all_inner_texts() == ["x", "y"]
    assert k_d.locator(".unit").inner_text() == "N·m"
    assert page.get_by_label("K_d, y").count() == 1  # each input is named with its axis
    assert "Allowed: 0.01–1000 N·m on each axis." in k_d.inner_text()
    assert "Default: x 35, y 10 N·m." in k_d.inner_text()
    # the other pairs of the law are there too, each with its two inputs
    for name in ("D_d", "lambda_z", "varsigma_K", "v_K", "varsigma_D", "v_D"):
        assert page.get_by_test_id(f"param-{name}").locator("input").count() == 2, name
    # a nullable number starts empty (none)
    assert page.get_by_test_id("param-rho_inf").input_value() == ""

    # out of range on y: refused in the browser, naming the axis; nothing is sent
    y.fill("2000")
    page.get_by_test_id("start-session").click()
    error = k_d.locator(".field-error")
    error.wait_for(timeout=5000)
    assert error.inner_text() == "K_d[y] must be at most 1000 N·m (maximum).", error.inner_text()
    assert y.get_attribute("aria-invalid") == "true" and x.get_attribute("aria-invalid") is None
    assert "K_d[y] must be at most 1000" in page.get_by_test_id("start-session-error").inner_text()
    assert page.evaluate("document.activeElement.dataset.testid") == "param-K_d-y"
    assert "/sessions/new" in page.url and posted == []
    k_d.screenshot(path=str(tmp_path / "pair-refused.png"))

    # the server's refusal (the browser's check bypassed by rewriting the request) goes next to the field
    def tamper(route):
        body = json.loads(route.request.post_data or "{}")
        body["params"]["K_d"] = [35, 2000]
        route.continue_(post_data=json.dumps(body))

    page.route("**/api/v1/sessions", tamper)
    y.fill("12")
    page.get_by_test_id("start-session").click()
    wait_for(lambda: "is above its maximum" in error.inner_text(), 10, "the server's refusal next to K_d")
    assert error.inner_text() == "K_d[y] = 2000 is above its maximum 1000 (N·m)", error.inner_text()
    assert y.get_attribute("aria-invalid") == "true" and x.get_attribute("aria-invalid") is None
    assert "/sessions/new" in page.url
    page.unroute("**/api/v1/sessions")

    # a valid pair: sent alone, as a list, and recorded with the session
    posted.clear()
    x.fill("40")
    y.fill("12.5")
    wait_for(lambda: error.is_hidden(), 5, "the message to clear once the values are valid")
    assert "changed" in (k_d.get_attribute("class") or "")
    page.get_by_test_id("params-form").screenshot(path=str(tmp_path / "pair-form.png"))
    # the picture of a form taller than the window leaves Chromium's scroll position to be restored at the next
    # focus change: let that happen now rather than between the press and the release of the click on Start
    page.get_by_test_id("start-session").focus()
    page.get_by_test_id("start-session").click()
    page.wait_for_url(re.compile(r"/sessions/\d+$"), timeout=15_000)
    session = int(page.url.rstrip("/").rsplit("/", 1)[-1])
    try:
        assert posted and posted[-1]["params"] == {"K_d": [40, 12.5]}, posted
        assert posted[-1]["device_id"] == "cable-arm-1" and posted[-1]["controller"] == "prescribed_performance"
        with stack_2dof.client() as client:
            recorded = client.get(f"/api/v1/sessions/{session}").json()
        assert recorded["controller"] == "prescribed_performance"
        assert recorded["params"] == {"K_d": [40.0, 12.5]}, recorded["params"]
    finally:
        with stack_2dof.client() as client:
            assert client.post(f"/api/v1/sessions/{session}/stop").status_code == 200
