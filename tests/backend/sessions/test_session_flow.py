"""A session end to end with real processes: launcher → backend + PVSED simulator + runtime over Zenoh.

Runs once on SQLite and once on PostgreSQL. Starts a session through the REST API, watches the live
WebSocket, stops it, reads the recording back; kills the runtime with SIGKILL mid-session and checks the
device's protective stop, the session's recorded data and the restart.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Iterator

import pytest
from websockets.sync.client import connect

from devices.adapters.replay.files import load_csv
from devices.protocol import recording
from tests.backend.conftest import BACKENDS
from tests.polling import wait_for
from benchmarks.stack import Stack, start_stack

pytestmark = pytest.mark.bus


@pytest.fixture(scope="module", params=BACKENDS)
def stack(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    url = request.getfixturevalue("postgres_server")() if request.param == "postgres" else ""
    running = start_stack(tmp_path_factory.mktemp(f"stack-{request.param}"), database_url=url)
    try:
        running.wait_devices_ready()
        yield running
    finally:
        code = running.stop()
        assert code == 0, running.log()


def _patient_id(client) -> int:
    """The first demo patient, with the device ready (a test before may have left it in a protective stop)."""
    device = next(d for d in client.get("/api/v1/devices").json() if d["device_id"] == "pvsed-1")
    if device["status"] in ("protective_stop", "estop"):
        assert client.post("/api/v1/devices/pvsed-1/reset").status_code == 200
    return client.get("/api/v1/patients").json()["items"][0]["id"]




def test_a_session_streams_live_is_recorded_and_listed(stack: Stack):
    with stack.client("therapist") as client:
        response = client.post("/api/v1/sessions", json={"patient_id": _patient_id(client), "device_id": "pvsed-1",
                                                         "controller": "tpi", "params": {"R_a": 5.0}})
        assert response.status_code == 201, response.text
        session = response.json()
        assert session["status"] == "running"
        early = client.get(f"/api/v1/sessions/{session['id']}/summary")
        assert early.status_code == 409 and "computed when it ends" in early.json()["detail"]
        token = client.headers["Authorization"].split()[1]
        ws_url = stack.url.replace("http", "ws") + f"/api/v1/sessions/{session['id']}/live?token={token}"
        samples, kinds, seqs = 0, set(), []
        with connect(ws_url, open_timeout=5) as ws:
            first = json.loads(ws.recv(timeout=5))
            assert first == {"type": "status", "status": "running"}
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline:
                message = json.loads(ws.recv(timeout=5))
                kinds.add(message["type"])
                if message["type"] == "telemetry":
                    samples += len(message["t"])
                    seqs.append(message["seq"])
                    # the runtime stamps each batch with the wall time of its last sample (same machine here)
                    assert abs(time.time() - message["wall_time"]) < 5.0, message["wall_time"]
                    assert set(message["series"]) >= {"q_ref_0", "q_0", "stiffness_0", "stiffness_ref_0", "tpi", "mode"}
        assert samples > 500, f"only {samples} live samples in 3 s"
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "live batches skipped a sequence number"

        stopped = client.post(f"/api/v1/sessions/{session['id']}/stop")
        assert stopped.status_code == 200, stopped.text
        assert stopped.json()["status"] == "stopped"
        # the recorder stores the stop event after the session's last batches: once it is in, all of them are
        kinds = wait_for(lambda: (k := [e["kind"] for e in client.get(f"/api/v1/sessions/{session['id']}/events")
                                     .json()])[-1:] == ["stopped"] and k, 10, "the recorded stop")
        assert kinds[0] == "started"
        recorded = client.get(f"/api/v1/sessions/{session['id']}").json()
        telemetry = client.get(f"/api/v1/sessions/{session['id']}/telemetry", params={"max_points": 200_000}).json()
        assert len(telemetry["t"]) == recorded["sample_count"] > 1000
        assert all(b > a for a, b in zip(telemetry["t"], telemetry["t"][1:])), "samples out of order or twice"
        listed = client.get("/api/v1/sessions", params={"patient_id": session["patient_id"]}).json()
        assert session["id"] in [s["id"] for s in listed["items"]]
        # the CSV export: the canonical recording, every sample once, readable by the replay adapter's reader
        export = client.get(f"/api/v1/sessions/{session['id']}/export.csv")
        assert export.status_code == 200 and export.headers["content-type"].startswith("text/csv")
        assert f'filename="session-{session["id"]}-' in export.headers["content-disposition"]
        lines = export.text.splitlines()
        comments = [line for line in lines if line.startswith("#")]
        assert comments[1] == "# controller: tpi" and any(line.startswith("# params: ") for line in comments)
        body = lines[len(comments):]
        assert body[0].split(",") == recording.header("tpi")
        assert len(body) - 1 == recorded["sample_count"]
        assert [float(row.split(",", 1)[0]) for row in body[1:4]] == telemetry["t"][:3]
        saved = stack.data_dir / f"export-{session['id']}.csv"
        saved.write_text(export.text)
        replayable = load_csv(saved)  # the replay adapter plays it back as a live device
        assert replayable.dof == 1 and len(replayable.t) == recorded["sample_count"]
        read_back = recording.read_csv(export.text.splitlines(keepends=True))  # and what draws it as a figure
        assert read_back.controller == "tpi" and len(read_back.t) == recorded["sample_count"]
        assert read_back.t[:3].tolist() == telemetry["t"][:3]
        # the summary, computed at the stop from the recording
        summary = wait_for(lambda: (r := client.get(f"/api/v1/sessions/{session['id']}/summary")).status_code == 200
                        and r.json(), 10, "the summary")
        assert summary["duration_s"] == pytest.approx(recorded["sample_count"] / 500.0, rel=0.02)
        assert 0 < summary["mean_abs_error"][0] < 0.5 and 16.9 <= summary["mean_stiffness"][0] <= 119.5
        assert summary["range_of_motion"][0] > 0.3  # the curl moves the elbow
        assert sum(summary["mode_fractions"].values()) == pytest.approx(1.0, abs=0.01)
        assert summary["patient_in_charge_share"] == summary["mode_fractions"]["patient_in_charge"]
        # the stiffness stays in the device's range and K_d is the healthy arm's, not a constant
        k = [v for v in telemetry["series"]["stiffness_measured_0"] if v is not None]
        assert 16.9 <= min(k) and max(k) <= 119.5
        assert len({round(v, 3) for v in telemetry["series"]["stiffness_ref_0"] if v is not None}) > 10


def test_clear_errors_for_unknown_patient_device_and_bad_parameter(stack: Stack):
    with stack.client("therapist") as client:
        body = {"patient_id": _patient_id(client), "device_id": "pvsed-1", "controller": "tpi", "params": {}}
        response = client.post("/api/v1/sessions", json={**body, "patient_id": 9999})
        assert response.status_code == 404 and response.json()["detail"] == "Patient 9999 not found"
        response = client.post("/api/v1/sessions", json={**body, "device_id": "nope-1"})
        assert response.status_code == 404 and "Device nope-1 is not known" in response.json()["detail"]
        response = client.post("/api/v1/sessions", json={**body, "params": {"R_a": 500}})
        assert response.status_code == 422 and "R_a" in response.text
        assert client.get("/api/v1/sessions").json()["total"] == 0 or all(
            s["status"] != "starting" for s in client.get("/api/v1/sessions").json()["items"])
        wrong = client.post("/api/v1/auth/login", data={"username": "therapist", "password": "wrong"})
        assert wrong.status_code == 401 and wrong.json()["detail"] == "Incorrect username or password"
    with stack.client("admin") as admin:  # a retired device stays on the bus but starts nothing
        device = next(d for d in admin.get("/api/v1/devices").json() if d["device_id"] == "pvsed-1")
        assert device["registered"] and device["online"] and device["name"] == "Elbow exoskeleton (simulated)"
        assert admin.patch("/api/v1/devices/pvsed-1", json={"retired": True}).json()["retired"] is True
        try:
            response = admin.post("/api/v1/sessions", json=body)
            assert response.status_code == 403  # admins manage devices; sessions are the clinicians' and therapists'
            with stack.client("therapist") as client:
                response = client.post("/api/v1/sessions", json=body)
                assert response.status_code == 409
                assert response.json()["detail"] == ("Device pvsed-1 is retired from service; pick another device, "
                                                     "or ask an administrator to bring it back")
        finally:
            assert admin.patch("/api/v1/devices/pvsed-1", json={"retired": False}).json()["retired"] is False


def test_killing_the_runtime_leaves_the_device_in_protective_stop_and_the_data_intact(stack: Stack):
    with stack.client("therapist") as client:
        response = client.post("/api/v1/sessions", json={"patient_id": _patient_id(client), "device_id": "pvsed-1",
                                                         "controller": "tpi", "params": {}})
        assert response.status_code == 201, response.text
        session_id = response.json()["id"]
        wait_for(lambda: client.get(f"/api/v1/sessions/{session_id}").json()["sample_count"] > 500, 10, "recording")
        os.kill(stack.pid("runtime-pvsed-1"), signal.SIGKILL)
        device = wait_for(lambda: next((d for d in client.get("/api/v1/devices").json()
                                     if d["device_id"] == "pvsed-1" and d["status"] == "protective_stop"), None),
                       5, "the protective stop")
        assert device["online"]
        session = wait_for(lambda: (s := client.get(f"/api/v1/sessions/{session_id}").json())["status"] == "interrupted"
                        and s, 5, "the session to be marked interrupted")
        assert "protective stop" in session["fault_reason"]
        telemetry = client.get(f"/api/v1/sessions/{session_id}/telemetry", params={"max_points": 200_000}).json()
        assert len(telemetry["t"]) == session["sample_count"] > 500
        # the launcher restarts the runtime; it comes up idle and the device needs an explicit reset
        wait_for(lambda: all(d["runtime_online"] for d in client.get("/api/v1/devices").json()
                          if d["device_id"] in stack.devices), 15, "the restart")
        refused = client.post("/api/v1/sessions", json={"patient_id": session["patient_id"], "device_id": "pvsed-1",
                                                        "controller": "tpi", "params": {}})
        assert refused.status_code == 409 and "reset it before starting" in refused.json()["detail"]
        assert client.post("/api/v1/devices/pvsed-1/reset").status_code == 200
        again = client.post("/api/v1/sessions", json={"patient_id": session["patient_id"], "device_id": "pvsed-1",
                                                      "controller": "tpi", "params": {}})
        assert again.status_code == 201, again.text
        assert client.post(f"/api/v1/sessions/{again.json()['id']}/stop").status_code == 200


def test_a_therapist_steers_the_running_session(stack: Stack):
    with stack.client("therapist") as client:
        response = client.post("/api/v1/sessions", json={"patient_id": _patient_id(client), "device_id": "pvsed-1",
                                                         "controller": "tpi", "params": {}})
        assert response.status_code == 201, response.text
        sid = response.json()["id"]
        base = f"/api/v1/sessions/{sid}"
        wait_for(lambda: client.get(base).json()["sample_count"] > 200, 10, "recording")

        forced = client.put(f"{base}/mode", json={"mode": "robot_in_charge"})
        assert forced.status_code == 200, forced.text
        time.sleep(1.5)  # the stiffness ramps at 200 N·m/rad/s towards 119.49
        stiffness = [v for v in client.get(f"{base}/telemetry", params={"start": 0, "max_points": 200_000})
                     .json()["series"]["stiffness_0"][-100:] if v is not None]
        assert min(stiffness) > 100, "forced robot-in-charge did not stiffen the joint"
        assert client.put(f"{base}/mode", json={"mode": "sideways"}).status_code == 422

        refused = client.patch(f"{base}/params", json={"R_a": 500})
        assert refused.status_code == 422 and "R_a = 500 is above its maximum 30" in refused.json()["detail"]
        changed = client.patch(f"{base}/params", json={"R_a": 6.0})
        assert changed.status_code == 200 and changed.json()["params"]["R_a"] == 6.0

        safety = client.get(f"{base}/safety").json()
        assert {k: safety[k] for k in ("device_online", "device_status", "runtime_online", "runtime_answered",
                                       "runtime_state", "backend_online", "supervision", "fault")} == {
            "device_online": True, "device_status": "active", "runtime_online": True, "runtime_answered": True,
            "runtime_state": "running", "backend_online": True, "supervision": "remote", "fault": ""}, safety
        # the forced stiffness ramp (200 N·m/rad/s) is the law's own: the supervisor's slew limit is not needed
        assert safety["rate_limited"] >= 0 and safety["saturated"] >= 0 and safety["states_missed"] >= 0

        assert client.post(f"{base}/pause").json()["status"] == "paused"
        assert client.get(f"{base}/safety").json()["runtime_state"] == "paused"
        assert client.post(f"{base}/resume").json()["status"] == "running"

        stopped = client.post(f"{base}/estop")
        assert stopped.status_code == 200 and stopped.json()["status"] == "faulted"
        wait_for(lambda: next(d for d in client.get("/api/v1/devices").json()
                           if d["device_id"] == "pvsed-1")["status"] == "estop", 5, "the device's E-stop")
        assert client.post(f"{base}/pause").status_code == 409
        assert client.get(f"{base}/safety").json()["device_status"] == "estop"
        kinds = wait_for(lambda: (k := [e["kind"] for e in client.get(f"{base}/events").json()])[-1:] == ["faulted"]
                      and k, 5, "the recorded end of the session")
        for kind in ("forced_mode", "params_changed", "paused", "resumed", "estop", "faulted"):
            assert kind in kinds, f"no {kind} event in {kinds}"
        assert client.post("/api/v1/devices/pvsed-1/reset").status_code == 200


def test_a_session_starts_from_a_preset_and_records_its_version(stack: Stack):
    with stack.client("clinician") as client:
        patient = _patient_id(client)
        created = client.post(f"/api/v1/patients/{patient}/presets",
                              json={"name": f"flow {time.monotonic_ns()}", "controller": "tpi",
                                    "params": {"R_a": 7.0, "beta": 0.4}, "note": "first"})
        assert created.status_code == 201, created.text
        preset = created.json()
        # checked against the online PVSED's own info (its limits are the nominal ones here)
        refused = client.post(f"/api/v1/presets/{preset['id']}/versions", json={"params": {"k_max": 150}})
        assert refused.status_code == 422
        assert refused.json()["detail"] == ("params.k_max: k_max = 150 is above the device's maximum stiffness "
                                            "119.49 (N·m/rad)")
        second = client.post(f"/api/v1/presets/{preset['id']}/versions",
                             json={"params": {"R_a": 6.0, "beta": 0.4}, "note": "tighter"})
        assert second.status_code == 201, second.text
        version = second.json()
        response = client.post("/api/v1/sessions", json={"patient_id": patient, "device_id": "pvsed-1",
                                                         "controller": "tpi", "preset_id": preset["id"],
                                                         "params": {"beta": 0.5}})
        assert response.status_code == 201, response.text
        session = response.json()
        assert (session["preset_version_id"], session["preset_id"], session["preset_version"]) == \
            (version["id"], preset["id"], 2)
        assert session["params"] == {"R_a": 6.0, "beta": 0.5}  # the version's, with the request's over them
        started = wait_for(lambda: next((e for e in client.get(f"/api/v1/sessions/{session['id']}/events").json()
                                      if e["kind"] == "started"), None), 5, "the started event")
        assert started["data"]["params"] == {"R_a": 6.0, "beta": 0.5}  # what the runtime runs
        assert client.post(f"/api/v1/sessions/{session['id']}/stop").status_code == 200
        # a later version does not change what the session ran
        client.post(f"/api/v1/presets/{preset['id']}/versions", json={"params": {"R_a": 9.0}})
        stored = client.get(f"/api/v1/sessions/{session['id']}").json()
        assert (stored["preset_version_id"], stored["preset_version"], stored["params"]) == \
            (version["id"], 2, {"R_a": 6.0, "beta": 0.5})


def test_an_mvc_calibration_runs_on_the_device_and_normalises_the_next_session(stack: Stack):
    with stack.client("therapist") as client:
        patient = _patient_id(client)
        base = f"/api/v1/patients/{patient}/calibrations"
        unknown = client.post(base, json={"device_id": "nope-1"})
        assert unknown.status_code == 409 and unknown.json()["detail"].startswith("Device nope-1 is not online")
        started = client.post(base, json={"device_id": "pvsed-1", "duration_s": 1.0})
        assert started.status_code == 202, started.text
        calibration = started.json()
        assert calibration["status"] == "running" and calibration["channels"] == ["biceps", "triceps"]
        done = wait_for(lambda: (c := client.get(f"{base}/{calibration['id']}").json())["status"] != "running" and c,
                     10, "the end of the trial")
        assert done["status"] == "done" and len(done["mvc_mV"]) == 2 and min(done["mvc_mV"]) > 0, done
        assert [c["id"] for c in client.get(base).json()][0] == calibration["id"]
        # the next session on the device normalises with it
        response = client.post("/api/v1/sessions", json={"patient_id": patient, "device_id": "pvsed-1",
                                                         "controller": "tpi", "params": {}})
        assert response.status_code == 201, response.text
        sid = response.json()["id"]
        busy = client.post(base, json={"device_id": "pvsed-1", "duration_s": 1.0})
        assert busy.status_code == 409 and "busy with session" in busy.json()["detail"]
        started_event = wait_for(lambda: next((e for e in client.get(f"/api/v1/sessions/{sid}/events").json()
                                            if e["kind"] == "started"), None), 5, "the started event")
        assert started_event["data"]["mvc_from"] == "patient"
        assert started_event["data"]["mvc"] == pytest.approx(done["mvc_mV"])
        assert client.post(f"/api/v1/sessions/{sid}/stop").status_code == 200
    with stack.client("admin") as admin:
        assert admin.post(base, json={"device_id": "pvsed-1"}).status_code == 403
        audit = admin.get("/api/v1/audit", params={"entity": "mvc_calibration"}).json()
        actions = {row["action"] for row in audit["items"]}
        assert {"calibration.start", "calibration.done"} <= actions, actions
