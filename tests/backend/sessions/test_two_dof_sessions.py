"""The two 2-DOF laws as a clinic runs them: launcher → backend + end-effector and cable-arm simulators + a
runtime per device over Zenoh, two sessions at once through the REST API. Checks the canonical columns
arrive and hold the laws' invariants, a forced mode and a parameter change reach the law, and a refusal
names the bound. SQLite only (the database path is the same code as for the TPI sessions)."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np
import pytest

from devices.protocol.columns import column_names
from benchmarks.stack import Stack, start_stack
from tests.polling import wait_for

pytestmark = pytest.mark.bus

DEVICES = {"end-effector-1": "stiffness_mapping", "cable-arm-1": "prescribed_performance"}


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    running = start_stack(tmp_path_factory.mktemp("stack-2dof"), devices=tuple(DEVICES))
    try:
        running.wait_devices_ready()
        yield running
    finally:
        code = running.stop()
        assert code == 0, running.log()


def every_tick_once(t: np.ndarray, period: float = 0.002) -> None:
    """No tick twice or out of order; a state the bus dropped under load (the device publishes with congestion
    control DROP, so that a slow subscriber never stalls its clock) may leave a rare gap."""
    steps = np.round(np.diff(t) / period)
    assert steps.min() == 1, "a tick twice or out of order"
    assert (steps.sum() - len(steps)) < 0.01 * len(t), f"{int(steps.sum() - len(steps))} ticks missing"


def _series(client, session_id: int) -> dict[str, np.ndarray]:
    data = client.get(f"/api/v1/sessions/{session_id}/telemetry", params={"max_points": 200_000}).json()
    return {"t": np.asarray(data["t"]), **{k: np.array([math.nan if v is None else v for v in values])
                                           for k, values in data["series"].items()}}


def _start_both(client, patient: int, attempts: int = 2) -> dict[str, int]:
    """Both sessions started and still running 4 s later: controller → session id.

    A device's watchdog that ended a session (no command for 40 ms) is the safe answer to a machine so
    starved that a runtime misses its period — seen at start-up on a loaded 2-core machine, with every
    control process real-time. That attempt is stopped, the devices are reset and the pair starts again;
    any other end of a session, or a second watchdog stop, fails the test."""
    for _ in range(attempts):
        sessions = {}
        for device, controller in DEVICES.items():
            response = client.post("/api/v1/sessions", json={"patient_id": patient, "device_id": device,
                                                             "controller": controller, "params": {}})
            assert response.status_code == 201, response.text
            sessions[controller] = response.json()["id"]
        time.sleep(4.0)
        ended = {}
        for session_id in sessions.values():
            state = client.get(f"/api/v1/sessions/{session_id}").json()
            if state["status"] != "running":
                ended[session_id] = (state, client.get(f"/api/v1/sessions/{session_id}/events").json())
        if not ended:
            return sessions
        assert all(any(e["kind"] == "watchdog" for e in events) for _, events in ended.values()), ended
        for session_id in sessions.values():
            client.post(f"/api/v1/sessions/{session_id}/stop")
        for device in DEVICES:
            wait_for(lambda: client.post(f"/api/v1/devices/{device}/reset").status_code == 200, 10,
                     f"{device} reset")
    raise AssertionError(f"the device's watchdog ended a session in each of {attempts} attempts: {ended}")


def test_both_2dof_laws_run_side_by_side(stack: Stack):
    with stack.client("therapist") as client:
        patient = client.get("/api/v1/patients").json()["items"][0]["id"]
        sessions = _start_both(client, patient)
        ppc = sessions["prescribed_performance"]
        refused = client.patch(f"/api/v1/sessions/{ppc}/params", json={"K_d": [35, 2000]})
        assert refused.status_code == 422
        assert "K_d[y] = 2000 is above its maximum 1000 (N·m)" in refused.json()["detail"]
        assert client.patch(f"/api/v1/sessions/{ppc}/params", json={"K_d": [50, 20]}).status_code == 200
        mapping = sessions["stiffness_mapping"]
        assert client.put(f"/api/v1/sessions/{mapping}/mode", json={"mode": "robot_in_charge"}).status_code == 200
        time.sleep(2.5)  # the mapping's stiffness ramps to k_max at 1000 N/m/s

        for controller, session_id in sessions.items():
            stopped = client.post(f"/api/v1/sessions/{session_id}/stop")
            assert stopped.status_code == 200, stopped.text
            assert stopped.json()["status"] == "stopped", stopped.json()

        s = _series(client, mapping)
        assert set(column_names("stiffness_mapping")) <= set(s)
        assert len(s["t"]) > 2500  # ~6.5 s at 500 Hz
        every_tick_once(s["t"])
        for name in ("q_0", "q_1", "x", "y", "tau_cmd_0", "tau_cmd_1", "stiffness_0", "force_x"):
            assert np.all(np.isfinite(s[name])), name
        assert np.abs(s["tau_cmd_0"]).max() <= 12.0 + 1e-6 and np.abs(s["tau_cmd_1"]).max() <= 4.8 + 1e-6
        assert np.hypot(s["x"] - s["x_ref"], s["y"] - s["y_ref"]).mean() < 0.03  # on the circle, within cm
        assert s["stiffness_0"][-100:].min() > 990.0 and np.all(s["mode"][-100:] == 2)  # forced robot-in-charge

        s = _series(client, ppc)
        assert set(column_names("prescribed_performance")) <= set(s)
        every_tick_once(s["t"])
        for i in (0, 1):
            assert np.all(np.abs(s[f"err_{i}"]) < s[f"bound_{i}"]), "the error left its prescribed bound"
            assert np.all(np.isnan(s[f"tau_h_{i}"]))  # no force sensor on the cable arm
        assert np.abs(s["tau_cmd_0"]).max() <= 40.0 + 1e-6 and np.abs(s["tau_cmd_1"]).max() <= 20.0 + 1e-6
        assert s["stiffness_ref_0"][0] == 35.0 and s["stiffness_ref_0"][-1] == 50.0  # the change reached the law
        events = [e["kind"] for e in client.get(f"/api/v1/sessions/{ppc}/events").json()]
        assert "params_changed" in events and "safety_stop" not in events
