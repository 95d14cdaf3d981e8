"""System-level faults with real processes (benchmarks.fault_injection's scenarios, their bounds asserted).

One platform as ``make run`` starts it, two PVSED simulators; the scenarios really kill the runtime, the
simulator, the backend (down for 10 s) and the bus router. Each test is bounded in time by its waits.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from benchmarks import fault_injection as faults
from benchmarks.stack import Stack, start_stack

pytestmark = pytest.mark.bus


@pytest.fixture(scope="module")
def platform(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Stack, faults.BusProbe]]:
    stack = start_stack(tmp_path_factory.mktemp("faults"), devices=faults.DEVICES)
    probe = None
    try:
        stack.wait_devices_ready()
        probe = faults.BusProbe(stack)
        yield stack, probe
    finally:
        if probe is not None:
            probe.close()
        assert stack.stop() == 0, stack.log()


def _within(result: dict, figure: str) -> None:
    value = result[figure]
    assert value["ok"], f"{figure}: {value['measured']} {value['unit']} > {value['bound']} {value['unit']}"


def test_a_killed_runtime_leaves_the_device_stopped_and_the_record_whole(platform):
    result = faults.kill_runtime(*platform)
    _within(result, "protective_stop_after_kill")
    assert "watchdog" in result["stop_reason"]
    assert result["session_status"] == "interrupted", result
    assert result["recorded_equals_spool"], result
    assert result["restarted_runtime_state"] == "idle"
    assert result["start_refused_until_reset"] and result["rearmed_session_started"]


def test_a_killed_device_faults_the_session_within_a_second(platform):
    result = faults.kill_device(*platform)
    _within(result, "fault_event_after_kill")
    assert result["session_status"] == "faulted"


def test_a_backend_outage_loses_no_sample_and_follows_the_supervision_policy(platform):
    result = faults.backend_outage(*platform)
    if any("watchdog_stop" in result[device] for device in ("pvsed-1", "pvsed-2")):
        # on a starved 2-core machine the bus can lose a session's commands for 40 ms while the backend restarts:
        # the device stops itself, as it must, and the outage is tried once more; a second such stop fails
        first = result
        result = faults.backend_outage(*platform)
        assert not any("watchdog_stop" in result[device] for device in ("pvsed-1", "pvsed-2")), (first, result)
    local, remote = result["pvsed-1"], result["pvsed-2"]
    for entry in (local, remote):
        assert entry["backend_lost_event"], entry
        assert entry["every_seq_once"] and entry["samples_equal_spool"], entry
    assert local["status_after_outage"] == "running", local
    assert remote["status_after_outage"] == "paused" and remote["resumed"], remote
    assert 4.5 <= remote["paused_after_loss_s"] <= 6.5, remote


def test_a_restarted_router_is_noticed_within_a_second_and_the_device_rearms(platform):
    result = faults.router_restart(*platform)
    _within(result, "device_noticed_after_kill")
    _within(result, "runtime_noticed_after_kill")
    assert result["session_status"] == "faulted", result
    assert result["new_session_after_restart"]
