"""Real-time factor of ``controllers.simulate``: each law in closed loop with its device simulator in lockstep
(physics, virtual patient, sEMG synthesis, the device node, the runtime's session loop with its sEMG
conditioning, law and supervisor; the messages passed as objects), as ``python -m controllers.simulate``
runs them. The PVSED also at 1 kHz control (its physics rate). ``realtime_factor_through_codec``: the same
run with every message encoded and decoded on the way, as on the bus (the record is the same bit for bit).

Baselines, measured in the same run (CPU time of this process, so that other load on the machine counts
less than wall time would):
- ``simulator_alone``: the device model in its node commanded with a fixed safe command (a Command object
  each period, the states delivered as objects and dropped) — what the physics,
  the virtual patient and the node cost per tick; ``closed_loop / simulator_alone`` says what the control
  side adds;
- ``plain_numpy``: the smallest closed loop written plainly with numpy — a 2-DOF arm (mass matrix solve,
  semi-implicit Euler) under PD control, one 2×2 solve and a few small-array operations per tick, the same
  number of ticks. Its real-time factor is what per-tick Python + numpy overhead alone allows on this machine;
- ``plumbing_alone`` (PVSED cases): the very closed loop with the science replaced by constants — the plant
  and virtual patient only advance the clock, the sensor model repeats its first reading, the TPI law repeats
  its first output — while the device node, the messages, the session loop, the binding, the supervisor,
  the sEMG synthesis and its conditioning run as usual. Its real-time factor is the most that any speed-up
  of the simulator's physics and of the law could give with this node and session loop.

What limits the speed, per case (``where_the_time_goes``, from a separate ``cProfile`` run of
``profile_s`` simulated seconds; the profiler inflates small calls, so the shares are indicative and the
real-time factors above come from the unprofiled run): the share of CPU time spent in each part of the
loop (own time of the functions in it: the simulator and virtual patient, the device node and the bus
codec, the session loop and supervisor, the control law, the sEMG conditioning, the generated
``__init__`` of the frozen dataclasses, numpy/scipy, Python's builtins and the rest) and the functions with the largest own time. ``python -m benchmarks.closed_loop
[seconds]`` prints the JSON.
"""

from __future__ import annotations

import cProfile
import time
from unittest import mock

import numpy as np

from controllers.simulate import run as simulate, summarise
from devices.node.node import DeviceNode
from devices.protocol import Command
from devices.sim.kinds import SimOptions, build_model

CASES = (  # (controller, device, control rate Hz)
    ("tpi", "pvsed", 500.0),
    ("tpi", "pvsed", 1000.0),
    ("stiffness_mapping", "end_effector", 500.0),
    ("prescribed_performance", "cable_arm", 500.0),
)
GOAL = {"pvsed": 20.0, "end_effector": 10.0, "cable_arm": 10.0}  # real-time factor


def _simulator_alone(device: str, seconds: float, rate_hz: float) -> float:
    model = build_model(device, SimOptions(patient="moderate", schedule="ppc" if device == "cable_arm" else "active"))
    node = DeviceNode(model, "bench-1", rate_hz=rate_hz, physics_rate_hz=max(1000.0, rate_hz),
                      deliver=lambda key, message: None)
    node.control("activate")
    info = node.info
    hold = {"motor_torque": [0.0] * info.dof}
    if "stiffness" in info.command_interfaces:
        hold["stiffness"] = list(info.stiffness_min)
    t0 = time.process_time()
    for i in range(int(seconds * rate_hz)):
        node.advance(1)
        node.accept_command(Command(device_id="bench-1", seq=i, state_seq=i, **hold))
    return time.process_time() - t0


def _plumbing_alone(seconds: float, rate_hz: float) -> float:
    """CPU time of the PVSED closed loop with its science replaced by constants (module docstring)."""
    import controllers.tpi
    import devices.sim.pvsed.device as pvsed_device

    first: dict = {}

    def clock_only(params, state, actuation, dt, rng):
        return state._replace(t=state.t + dt)

    def first_reading(params, state):
        if "reading" not in first:
            first["reading"] = observe(params, state)
        return first["reading"]

    def first_output(params, state, inputs, dt):
        if "law" not in first:
            first["law"] = law_step(params, state, inputs, dt)
        return first["law"]

    observe, law_step = pvsed_device.observe, controllers.tpi.step
    with mock.patch.object(pvsed_device, "advance", clock_only), \
            mock.patch.object(pvsed_device, "observe", first_reading), \
            mock.patch.object(controllers.tpi, "step", first_output):
        t0 = time.process_time()
        record = simulate("tpi", "pvsed", patient="moderate", seconds=seconds, rate_hz=rate_hz)
        elapsed = time.process_time() - t0
    if record.fault or len(record.t) < seconds * rate_hz - 1:
        raise RuntimeError(f"the plumbing-alone run ended early: {record.fault or len(record.t)}")
    return elapsed


def _plain_numpy(ticks: int, dt: float) -> float:
    q, qd = np.array([0.3, 0.8]), np.zeros(2)
    kp, kd = np.array([60.0, 30.0]), np.array([4.0, 2.0])
    t0 = time.process_time()
    for k in range(ticks):
        q_ref = np.array([0.3 + 0.2 * np.sin(k * dt), 0.8 + 0.3 * np.sin(0.7 * k * dt)])
        tau = kp * (q_ref - q) - kd * qd
        c2 = np.cos(q[1])
        M = np.array([[0.35 + 0.1 * c2, 0.05 + 0.05 * c2], [0.05 + 0.05 * c2, 0.05]])
        qd = qd + dt * np.linalg.solve(M, tau - 0.5 * qd)
        q = q + dt * qd
    return time.process_time() - t0


PARTS = (  # (part of the loop, path fragments of its source files), first match wins
    ("simulator_and_patient", ("devices/sim/",)),
    ("node_and_bus_codec", ("devices/node/", "devices/protocol/", "msgspec")),
    ("session_loop_and_supervisor", ("controllers/runtime/", "controllers/simulate/")),
    ("semg_conditioning", ("controllers/emg/",)),
    ("control_law", ("controllers/",)),
    ("numpy_scipy", ("numpy", "scipy")),
)


def _part(filename: str, function: str) -> str:
    if filename == "<string>" and function == "__init__":
        return "dataclass_init"  # the generated __init__ of the (frozen) dataclasses: state, inputs, outputs
    for name, fragments in PARTS:
        if any(f in filename or f in function for f in fragments):
            return name
    return "python_builtins" if not filename else "other"


def _where_the_time_goes(controller: str, device: str, rate: float, seconds: float, top: int = 8) -> dict:
    profile = cProfile.Profile()
    profile.enable()
    simulate(controller, device, patient="moderate", seconds=seconds, rate_hz=rate)
    profile.disable()
    # the profiler's own entries, one per code object (pstats merges entries of the same file, line and name,
    # e.g. every dataclass's generated __init__, into one and keeps only the last)
    own: dict[tuple[str, int, str], float] = {}
    for entry in profile.getstats():
        code = entry.code
        if isinstance(code, str):  # a builtin
            key = ("", 0, code)
        else:
            key = (code.co_filename.replace("\\", "/"), code.co_firstlineno,
                   code.co_name if code.co_filename == "<string>" else code.co_qualname)
        own[key] = own.get(key, 0.0) + entry.inlinetime
    total = sum(own.values()) or 1.0
    parts: dict[str, float] = {}
    for (filename, _, function), seconds_own in own.items():
        part = _part(filename, function)
        parts[part] = parts.get(part, 0.0) + seconds_own
    rows = sorted(((t, f"{'/'.join(f.split('/')[-2:]) or 'builtin'}:{line}({name})") for (f, line, name), t in own.items()),
                  reverse=True)
    return {"profile_s": seconds,
            "share_pct": {k: round(100.0 * v / total, 1) for k, v in sorted(parts.items(), key=lambda kv: -kv[1])},
            "top_own_time_pct": {name: round(100.0 * t / total, 1) for t, name in rows[:top]}}


def run(seconds: float = 60.0, profile_s: float = 3.0) -> dict:
    results: dict = {}
    for controller, device, rate in CASES:
        baseline = _simulator_alone(device, seconds, rate)
        plain = _plain_numpy(int(seconds * rate), 1.0 / rate)
        t0 = time.process_time()
        record = simulate(controller, device, patient="moderate", seconds=seconds, rate_hz=rate)
        total = time.process_time() - t0
        t0 = time.process_time()
        simulate(controller, device, patient="moderate", seconds=seconds, rate_hz=rate, through_codec=True)
        total_codec = time.process_time() - t0
        summary = summarise(record.series, record.modes, record.duration_s)
        rtf = seconds / total
        results[f"{controller}_on_{device}_{rate:g}hz"] = {
            "simulated_s": seconds,
            "closed_loop_cpu_s": round(total, 3),
            "realtime_factor": round(rtf, 1),
            "goal_realtime_factor": GOAL[device],
            "meets_goal": bool(rtf >= GOAL[device]),
            "realtime_factor_through_codec": round(seconds / total_codec, 1),
            "realtime_factor_simulator_alone": round(seconds / baseline, 1),
            "realtime_factor_plain_numpy": round(seconds / plain, 1),
            "closed_loop_vs_simulator_alone": round(total / baseline, 2),
            "closed_loop_vs_plain_numpy": round(total / plain, 2),
            "us_per_tick": round(total / (seconds * rate) * 1e6, 1),
            "control_side_us_per_tick": round((total - baseline) / (seconds * rate) * 1e6, 1),
            "fault": record.fault or "none",
            "mean_abs_error_rad": [round(v, 4) for v in summary["mean_abs_error"]],
        }
        if device == "pvsed":
            plumbing = _plumbing_alone(seconds, rate)
            results[f"{controller}_on_{device}_{rate:g}hz"].update({
                "realtime_factor_plumbing_alone": round(seconds / plumbing, 1),
                "science_us_per_tick": round((total - plumbing) / (seconds * rate) * 1e6, 1),
            })
        if profile_s > 0:
            results[f"{controller}_on_{device}_{rate:g}hz"]["where_the_time_goes"] = _where_the_time_goes(
                controller, device, rate, min(profile_s, seconds))
    return results


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run(float(sys.argv[1]) if len(sys.argv) > 1 else 60.0), indent=2))
