"""Real-time factor of one control session in lockstep: PVSED simulator (physics, virtual patient, sEMG
synthesis) + bus codec + the runtime's session loop (sEMG conditioning, K_d, TPI law, supervisor).

Baseline, measured in the same run: the simulator alone, commanded with a fixed safe command, so the
ratio says what the control side costs per tick. Both in CPU time of this process (``process_time``).
"""

from __future__ import annotations

import time

from controllers.runtime.session import SessionLoop
from devices.node.node import DeviceNode
from devices.protocol import Command, DeviceState, EmgBlock, ReferenceState, decode, encode
from devices.sim.cli import build_model


def _node(inbox: list) -> DeviceNode:
    node = DeviceNode(build_model("pvsed", patient="moderate"), "bench-1",
                      publish=lambda key, payload: inbox.append((key, payload)))
    node.control("activate")
    return node


def _simulator_alone(seconds: float) -> float:
    inbox: list = []
    node = _node(inbox)
    t0 = time.process_time()
    for i in range(int(seconds * node.rate_hz)):
        node.advance(1)
        inbox.clear()
        node.on_command(encode(Command(device_id="bench-1", seq=i, state_seq=i, motor_torque=[0.0],
                                       stiffness=[16.95])))
    return time.process_time() - t0


def _with_controller(seconds: float) -> tuple[float, int, str]:
    inbox: list = []
    node = _node(inbox)
    loop = SessionLoop("1", "tpi", {}, node.info, {"mass_kg": 70.0, "forearm_length_m": 0.41})
    batches = 0
    fault = ""
    t0 = time.process_time()
    for _ in range(int(seconds * node.rate_hz)):
        node.advance(1)
        for key, payload in inbox:
            message = decode(key, payload)
            if isinstance(message, EmgBlock):
                loop.on_emg(message)
            elif isinstance(message, ReferenceState):
                loop.on_reference(message)
            elif isinstance(message, DeviceState):
                result = loop.on_state(message)
                fault = fault or result.fault
                if result.command is not None:
                    node.on_command(encode(result.command))
                batches += result.batch is not None
        inbox.clear()
    return time.process_time() - t0, batches, fault


def run(seconds: float = 60.0) -> dict:
    baseline = _simulator_alone(seconds)
    total, batches, fault = _with_controller(seconds)
    return {
        "simulated_s": seconds,
        "simulator_alone_cpu_s": round(baseline, 3),
        "simulator_plus_controller_cpu_s": round(total, 3),
        "realtime_factor_simulator": round(seconds / baseline, 1),
        "realtime_factor_closed_loop": round(seconds / total, 1),
        "closed_loop_vs_simulator": round(total / baseline, 2),
        "controller_us_per_tick": round((total - baseline) / (seconds * 500) * 1e6, 1),
        "telemetry_batches": batches,
        "fault": fault or "none",
    }
