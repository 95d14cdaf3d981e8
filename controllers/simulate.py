"""The offline closed-loop simulator: the PVSED simulator in its device node (lockstep, 500 Hz control,
1 kHz physics) against the runtime's very SessionLoop with the TPI law, through the real bus codec — the
same code a session over the bus runs, without processes or a wall clock.

Two things a lockstep run hides are added on purpose: a command latency (``delay_periods``: commands wait in
a queue for that many extra control periods before ``node.on_command``, as over the bus where they arrive
one or two periods late) and a session that starts while the virtual patient's arm is already moving
(``activate_at_s``: the device stays compliant until then). Next to the session's own telemetry the run
keeps the simulator's ground truth per control period (true human torque, spring deflection, link speed).

``python -m controllers.simulate [seconds]`` prints the table of every profile and scenario; tests and
benchmarks call ``run_session``.
"""

from __future__ import annotations

import collections
import math
import sys
from dataclasses import dataclass, field

import numpy as np

from controllers.runtime.session import SessionLoop
from devices.node.node import DeviceNode
from devices.protocol import DeviceState, EmgBlock, ReferenceState, decode, encode
from devices.protocol.columns import MODE_NAMES
from devices.sim.pvsed.device import PvsedDevice

PATIENT = {"mass_kg": 70.0, "forearm_length_m": 0.41}  # the simulator's default subject
MODES = ("patient_in_charge", "cooperation", "robot_in_charge")


@dataclass
class Run:
    """Telemetry (``series``: the session's columns, ``t``) and ground truth (``truth``: true_tau_h,
    deflection, omega in SI), both per control period from the first commanded one; ``fault``: the
    session's or the device's fault text ("" when none); ``torque_max``: the device's limit (N m)."""

    t: np.ndarray
    series: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    modes: np.ndarray
    fault: str
    fault_t: float
    torque_max: float
    deflection_max: float
    velocity_max: float
    info: dict = field(default_factory=dict)
    events: list = field(default_factory=list)  # the session's SessionEvents

    @property
    def error_deg(self) -> np.ndarray:
        return np.degrees(self.series["theta_ref"] - self.series["theta"])

    def share(self, mode: str) -> float:
        return float(np.mean(self.modes == mode))

    def summary(self) -> dict:
        s, g = self.series, self.truth
        torque = np.abs(s["motor_torque"])
        return {
            "fault": self.fault or None,
            "mean_abs_error_deg": round(float(np.mean(np.abs(self.error_deg))), 2),
            "max_abs_motor_torque": round(float(torque.max()), 1),
            "p99_abs_motor_torque": round(float(np.percentile(torque, 99)), 1),
            "mean_K": round(float(np.mean(s["stiffness"])), 2),
            "modes": {m: round(self.share(m), 3) for m in MODES},
            "tau_h_hat": [round(float(s["tau_h"].min()), 1), round(float(s["tau_h"].max()), 1)],
            "true_tau_h": [round(float(g["true_tau_h"].min()), 1), round(float(g["true_tau_h"].max()), 1)],
            "max_deflection_deg": round(float(np.degrees(np.abs(g["deflection"]).max())), 1),
            "max_speed": round(float(np.abs(g["omega"]).max()), 2),
        }


def run_session(profile: str = "moderate", seconds: float = 10.0, params: dict | None = None, *,
                delay_periods: int = 0, activate_at_s: float = 0.0, mode: str | None = None,
                seed: int = 0, rate_hz: float = 500.0) -> Run:
    """Run ``seconds`` of session from ``activate_at_s`` (device time) and return the record."""
    model = PvsedDevice.from_profile(profile, seed=seed)
    inbox: list = []
    node = DeviceNode(model, "pvsed-1", rate_hz=rate_hz, publish=lambda key, payload: inbox.append((key, payload)))
    plant = model.params.plant
    queue: collections.deque = collections.deque()
    loop: SessionLoop | None = None
    truth: dict[float, tuple[float, float, float]] = {}
    rows_t: list[float] = []
    rows: dict[str, list[float]] = collections.defaultdict(list)
    modes: list[str] = []
    fault, fault_t = "", math.nan
    events: list = []
    start = int(round(activate_at_s * rate_hz))
    for i in range(start + int(round(seconds * rate_hz))):
        if i == start:
            node.control("activate")
            loop = SessionLoop("s1", "tpi", params or {}, node.info, PATIENT)
            if mode:
                loop.set_mode(mode)
        while queue and queue[0][0] <= i:
            node.on_command(queue.popleft()[1])
        p = model.state.plant  # what the state published in this tick shows
        truth[round(node.t, 6)] = (model.state.human_torque, p.theta_1 - p.theta_j, p.omega_j)
        node.advance(1)
        for key, payload in inbox:
            if loop is None:
                continue
            message = decode(key, payload)
            if isinstance(message, EmgBlock):
                loop.on_emg(message)
            elif isinstance(message, ReferenceState):
                loop.on_reference(message)
            elif isinstance(message, DeviceState):
                result = loop.on_state(message)
                events.extend(result.events)
                if result.fault and not fault:
                    fault, fault_t = result.fault, message.t
                if result.command is not None:
                    queue.append((i + 1 + delay_periods, encode(result.command)))
                if result.batch is not None:
                    _collect(result.batch, rows_t, rows, modes)
        inbox.clear()
        if loop is not None and node.status != "active" and not fault:
            fault, fault_t = f"device {node.status}: {node.reason}", node.t
        if fault:
            break
    if loop is not None and (batch := loop.flush()) is not None:
        _collect(batch, rows_t, rows, modes)
    t = np.asarray(rows_t)
    gt = np.array([truth[round(x, 6)] for x in t]).reshape(-1, 3)
    return Run(t=t, series={k: np.asarray(v) for k, v in rows.items()},
               truth={"true_tau_h": gt[:, 0], "deflection": gt[:, 1], "omega": gt[:, 2]},
               modes=np.asarray(modes), fault=fault, fault_t=fault_t, torque_max=plant.torque_max,
               deflection_max=plant.deflection_max, velocity_max=node.info.velocity_max[0],
               info={"profile": profile, "delay_periods": delay_periods, "activate_at_s": activate_at_s,
                     "mode": mode or "auto", "seconds": seconds}, events=events)


def _collect(batch, rows_t, rows, modes) -> None:
    rows_t.extend(batch.t)
    for name, values in batch.series.items():
        rows[name].extend(values)
    modes.extend(MODE_NAMES.get(int(c), "") for c in batch.series["mode"])


SCENARIOS = {  # name: keyword arguments of run_session
    "lockstep": {},
    "delay 1": {"delay_periods": 1},
    "delay 2": {"delay_periods": 2},
    "delay 2, start mid-curl": {"delay_periods": 2, "activate_at_s": 3.0},
}


def main(seconds: float = 60.0) -> None:
    print(f"{seconds:g} s of curls per run; error = mean |theta_ref - theta| (deg), torque = motor torque (N m)")
    cases = [(p, name, kw) for p in ("mild", "moderate", "severe") for name, kw in SCENARIOS.items()]
    cases += [(p, f"forced {m}", {"mode": m}) for p in ("mild", "moderate", "severe")
              for m in ("patient_in_charge", "robot_in_charge")]
    for profile, name, kw in cases:
        r = run_session(profile, seconds, **kw).summary()
        modes = " ".join(f"{m.split('_')[0]} {v:.2f}" for m, v in r["modes"].items())
        print(f"{profile:9s} {name:25s} fault {r['fault'] or 'none':5s} error {r['mean_abs_error_deg']:5.2f}  "
              f"torque max {r['max_abs_motor_torque']:5.1f} p99 {r['p99_abs_motor_torque']:5.1f}  "
              f"K {r['mean_K']:6.2f}  {modes}  tau_h_hat {r['tau_h_hat']} (true {r['true_tau_h']})  "
              f"deflection {r['max_deflection_deg']:4.1f} deg  speed {r['max_speed']:.2f} rad/s", flush=True)


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 60.0)
