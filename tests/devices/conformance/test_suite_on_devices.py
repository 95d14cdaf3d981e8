"""The conformance suite as a real process against real device processes on one bus.

Every kind in ``KINDS_UNDER_TEST`` must conform; a deliberately broken device must not, and the report
must name the check it fails. Adding a kind is one entry in ``KINDS_UNDER_TEST``.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import pytest

from devices.conformance import Config, Context, Probe, run_suite
from devices.protocol.bus import open_session
from tests.devices.conformance.processes import ENV, REPO, free_port

pytestmark = pytest.mark.bus

# the protocol does not depend on the virtual patient; its two extremes (the strongest and the limpest arm
# against the device) stand for the rest, each a five-second suite run
PATIENTS = ("healthy", "flaccid")


@dataclass(frozen=True)
class DeviceUnderTest:
    kind: str  # a devices.sim kind
    args: tuple[str, ...] = ()  # extra `python -m devices.sim` arguments

    @property
    def name(self) -> str:
        return "-".join([self.kind.replace("_", "-"), *(a for a in self.args if not a.startswith("--"))])


KINDS_UNDER_TEST: list[DeviceUnderTest] = [
    DeviceUnderTest("mock"),
    *(DeviceUnderTest(kind, ("--patient", patient)) for kind in ("pvsed", "end_effector", "cable_arm")
      for patient in PATIENTS),
]


@pytest.mark.parametrize("device", KINDS_UNDER_TEST, ids=lambda d: d.name)
def test_device_conforms(bus, device: DeviceUnderTest):
    device_id = f"conf-{device.name}"
    proc = bus.start_sim(device.kind, device_id, *device.args)
    try:
        run = bus.run(device_id)
    finally:
        bus.stop(proc)
    assert run.returncode == 0, run.explain()
    assert run.report["passed"] and run.report["failed_checks"] == [], run.explain()
    names = [c["name"] for c in run.report["checks"]]
    assert names[:3] == ["liveliness", "info", "state_stream"] and names[-1] == "final_state"
    assert "CONFORMS" in run.stdout
    watchdog = run.check("watchdog")["measured"]
    stream = run.check("state_stream")["measured"]
    assert watchdog["latency_device_ms"] <= watchdog["limit_ms"]
    assert run.report["duration_s"] < 15.0
    print(f"\n{device_id}: watchdog {watchdog['latency_device_ms']:.1f} ms device clock, "
          f"{watchdog['latency_wall_ms']:.1f} ms wall; state {stream['rate_device_hz']:.1f} Hz device clock, "
          f"{stream['rate_wall_hz']:.1f} Hz received, max wall gap {stream['wall_gap_max_ms']:.1f} ms; "
          f"suite {run.report['duration_s']:.1f} s")


def test_broken_devices_fail_and_the_failing_check_is_named(bus):
    no_watchdog = bus.start_broken("no_watchdog", "broken-wd")
    skipping = bus.start_broken("skips_seqs", "broken-seq")
    try:
        runs = {"broken-wd": bus.suite("broken-wd"), "broken-seq": bus.suite("broken-seq", "--only", "state_stream")}
        wd, seq = (bus.result(proc) for proc in runs.values())
    finally:
        bus.stop(no_watchdog)
        bus.stop(skipping)

    assert wd.returncode == 1, wd.explain()
    assert wd.report["failed_checks"] == ["watchdog"], wd.explain()
    assert "FAIL watchdog" in wd.stdout and "no protective_stop" in wd.check("watchdog")["detail"]
    assert "DOES NOT CONFORM" in wd.stdout

    assert seq.returncode == 1, seq.explain()
    assert seq.report["failed_checks"] == ["state_stream"], seq.explain()
    problems = seq.check("state_stream")["problems"]  # 4 % skipped: seq outruns the device clock
    assert any(p.startswith("rate on the device clock 52") and "info says 500 Hz" in p for p in problems), problems
    assert any("strays" in p and "from seq / rate_hz" in p for p in problems), problems
    assert [c["name"] for c in seq.report["checks"]] == ["info", "state_stream", "final_state"]


def test_a_silent_device_fails_quickly_instead_of_hanging(bus):
    run = bus.run("nobody-home", wait_s=1.0)
    assert run.returncode == 1, run.explain()
    assert "liveliness" in run.report["failed_checks"] and "info" in run.report["failed_checks"]
    assert "no liveliness token" in run.check("liveliness")["detail"]
    assert run.check("watchdog")["detail"] == "no valid DeviceInfo (see the info check)"
    assert run.report["duration_s"] < 10.0


def test_no_bus_exits_2_with_the_reason():
    port = free_port()  # nobody listens there
    done = subprocess.run([sys.executable, "-m", "devices.conformance", "dev-1", "--mode", "client",
                           "--connect", f"tcp/127.0.0.1:{port}", "--wait-s", "1"], cwd=REPO, env=ENV,
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "cannot open the bus (mode=client" in done.stderr


def test_checks_run_from_python_against_a_device_process(bus):
    """The suite as a library: a test opens its own session and runs chosen checks."""
    proc = bus.start_sim("mock", "conf-lib")
    session = open_session("client", connect=bus.endpoint)
    probe = Probe(session, "conf-lib")
    try:
        results = run_suite(Context(probe, Config(wait_s=30.0)), only=["liveliness", "lifecycle", "estop"])
    finally:
        probe.close()
        session.close()
        bus.stop(proc)
    assert [r.name for r in results] == ["liveliness", "info", "lifecycle", "estop", "final_state"]
    assert all(r.passed for r in results), [(r.name, r.detail) for r in results]
    lifecycle = next(r for r in results if r.name == "lifecycle")
    assert lifecycle.measured["commands_applied"] >= 0.5 * lifecycle.measured["commands_sent"] > 0
