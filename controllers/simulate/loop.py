"""One closed-loop session in one process: a device simulator in its device node (lockstep, no wall clock)
against the runtime's very SessionLoop and binding — the same code a session over the bus runs, without
processes. The messages pass as objects (``DeviceNode(deliver=…)``, ``accept_command``); with
``through_codec`` each one is encoded and decoded on the way, as on the bus. Both give the same record,
bit for bit (tests/controllers/simulate), because the codec round trip is exact: msgpack float64.

Two things a lockstep run hides can be added on purpose: a command latency (``delay_periods``: commands
wait in a queue for that many extra control periods before the node takes them, as over the bus where they
arrive one or two periods late) and a session that starts while the virtual patient's arm is already
moving (``activate_at_s``: the device stays compliant until then). Next to the session's telemetry the run
keeps the simulator's ground truth per control period (``TRUTH``: what no sensor of the device shows).
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from controllers.registry import REGISTRY
from controllers.runtime.session import SessionLoop
from devices.node.node import DeviceNode
from devices.protocol import DeviceState, EmgBlock, ReferenceState, decode, encode
from devices.protocol.columns import mode_name
from devices.sim.kinds import SimOptions, build_model, kind

DEVICE_FOR = {name: spec.device_kinds[0] for name, spec in REGISTRY.items()}  # each law's own device kind


def patient_record(info) -> dict[str, Any]:
    """The patient record a simulated session gets: the simulator's subject, as its ``info.extra`` states it
    (body mass, forearm-and-hand length), or nothing when the device does not say."""
    extra = info.extra
    if "body_mass_kg" in extra and "forearm_hand_length_m" in extra:
        return {"mass_kg": float(extra["body_mass_kg"]), "forearm_length_m": float(extra["forearm_hand_length_m"])}
    return {}


def _pvsed_truth(model) -> tuple[float, ...]:
    p = model.state.plant
    return model.state.human_torque, p.theta_1 - p.theta_j, p.omega_j


def _end_effector_truth(model) -> tuple[float, ...]:
    o = model.outputs
    return (*o.handle, *o.target, *o.arm_force[:2])


def _cable_arm_truth(model) -> tuple[float, ...]:
    o = model.outputs
    return (*o.handle, *o.handle_ref, *o.human_torque)


TRUTH: dict[str, tuple[tuple[str, ...], Callable]] = {  # kind: (names, the model's state → values), SI
    "pvsed": (("true_tau_h", "deflection", "omega"), _pvsed_truth),
    "end_effector": (("handle_x", "handle_y", "target_x", "target_y", "arm_force_x", "arm_force_y"),
                     _end_effector_truth),
    "cable_arm": (("handle_x", "handle_y", "handle_ref_x", "handle_ref_y", "true_tau_h_0", "true_tau_h_1"),
                  _cable_arm_truth),
}


@dataclass
class Run:
    """A session's record. ``t`` (n,) s and ``series`` (the controller's columns, each (n,), SI): one entry
    per control period from the first commanded one; ``modes`` (n,) mode names; ``truth``: the simulator's
    ground truth at the same periods (``TRUTH``); ``fault``: the session's or the device's fault text ("" when
    none) and ``fault_t`` its device time; ``events``: the session's SessionEvents; ``info``: the device's
    DeviceInfo; ``wall_s``: how long the run took (s); ``supervision``: how often the runtime's safety
    supervisor saturated or slew-limited a set-point (``saturated``, ``rate_limited`` control ticks)."""

    controller: str
    device: str
    t: np.ndarray
    series: dict[str, np.ndarray]
    modes: np.ndarray
    truth: dict[str, np.ndarray]
    fault: str
    fault_t: float
    info: Any
    events: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    wall_s: float = math.nan
    supervision: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(len(self.t) / self.info.rate_hz)

    def share(self, mode: str) -> float:
        return float(np.mean(self.modes == mode)) if len(self.modes) else 0.0

    def after(self, t0: float) -> np.ndarray:
        """Mask of the periods at device time ≥ t0 (s)."""
        return self.t >= t0


def run(controller: str = "tpi", device: str | None = None, *, patient: str = "moderate",
        schedule: str | None = None, seconds: float = 10.0, params: dict | None = None, load_kg: float = 0.0,
        seed: int = 0, rate_hz: float | None = None, physics_rate_hz: float | None = None,
        delay_periods: int = 0, activate_at_s: float = 0.0, mode: str | None = None,
        patient_params: dict | None = None, through_codec: bool = False,
        progress: Callable[[float, float], None] | None = None) -> Run:
    """Run ``seconds`` of session from ``activate_at_s`` (device time) and return the record.

    ``device`` defaults to the controller's own kind; ``schedule`` to the kind's usual one (``ppc`` on the
    cable arm, ``active`` elsewhere); ``rate_hz`` / ``physics_rate_hz`` to the kind's rates. ``progress(done_s,
    total_s)`` is called about once per simulated second. Deterministic for a seed.
    """
    device = device or DEVICE_FOR.get(controller, "")
    spec = kind(device)
    rate_hz = rate_hz or spec.rate_hz
    physics_rate_hz = physics_rate_hz or max(spec.physics_rate_hz, rate_hz)
    if schedule is None:
        schedule = "ppc" if device == "cable_arm" else "active"
    options = SimOptions(patient=patient, schedule=schedule, load_kg=load_kg, seed=seed,
                         patient_params=dict(patient_params or {}))
    model = build_model(device, options)
    inbox: list = []

    def post(key, item):
        inbox.append((key, item))

    node = DeviceNode(model, f"{device.replace('_', '-')}-sim", rate_hz=rate_hz, physics_rate_hz=physics_rate_hz,
                      publish=post if through_codec else None, deliver=None if through_codec else post)
    take_command = node.on_command if through_codec else node.accept_command
    truth_names, truth_of = TRUTH.get(device, ((), lambda m: ()))
    queue: collections.deque = collections.deque()
    loop: SessionLoop | None = None
    truth_t: list[float] = []  # device time of each state published in a session, and the truth then
    truth_v: list[tuple[float, ...]] = []
    rows_t: list[float] = []
    rows: dict[str, list[float]] = collections.defaultdict(list)
    fault, fault_t = "", math.nan
    events: list = []
    start = int(round(activate_at_s * rate_hz))
    total = start + int(round(seconds * rate_hz))
    every = max(1, int(round(rate_hz)))
    wall0 = time.perf_counter()
    for i in range(total):
        if i == start:
            node.control("activate")
            loop = SessionLoop("sim", controller, params or {}, node.info, patient_record(node.info))
            if mode:
                events.append(loop.set_mode(mode))
        while queue and queue[0][0] <= i:
            take_command(queue.popleft()[1])
        if loop is not None:
            truth_t.append(node.t)  # what the state published in this tick shows
            truth_v.append(truth_of(model))
        node.tick()
        for key, item in inbox:
            if loop is None:
                continue
            message = decode(key, item) if through_codec else item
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
                    queue.append((i + 1 + delay_periods, encode(result.command) if through_codec else result.command))
                if result.batch is not None:
                    _collect(result.batch, rows_t, rows)
        inbox.clear()
        if loop is not None and node.status != "active" and not fault:
            fault, fault_t = f"device {node.status}: {node.reason}", node.t
        if fault:
            break
        if progress is not None and i >= start and (i - start + 1) % every == 0:
            progress((i - start + 1) / rate_hz, seconds)
    if loop is not None and (batch := loop.flush()) is not None:
        _collect(batch, rows_t, rows)
    wall = time.perf_counter() - wall0
    t = np.asarray(rows_t)
    gt = _truth_at(t, truth_t, truth_v, len(truth_names))
    codes = np.asarray(rows.get("mode", []), dtype=float)
    modes = np.array([mode_name(c) for c in codes], dtype=object)
    settings = {"controller": controller, "device": device, "patient": patient, "schedule": schedule,
                "load_kg": load_kg, "seed": seed, "rate_hz": rate_hz, "physics_rate_hz": physics_rate_hz,
                "delay_periods": delay_periods, "activate_at_s": activate_at_s, "mode": mode or "auto",
                "seconds": seconds, "params": dict(params or {})}
    return Run(controller=controller, device=device, t=t, series={k: np.asarray(v) for k, v in rows.items()},
               modes=modes, truth={name: gt[:, j] for j, name in enumerate(truth_names)}, fault=fault,
               fault_t=fault_t, info=node.info, events=events, settings=settings, wall_s=wall,
               supervision={"saturated": loop.supervisor.saturations if loop else 0,
                            "rate_limited": loop.supervisor.rate_limited if loop else 0})


def _truth_at(t: np.ndarray, truth_t: list[float], truth_v: list[tuple[float, ...]], width: int) -> np.ndarray:
    """The truth rows (len(t), width) at the recorded times: each t is the device time of a published
    state, the very float stored in ``truth_t``."""
    at = dict(zip(truth_t, truth_v))
    return np.array([at[x] for x in t], dtype=float).reshape(len(t), width)


def _collect(batch, rows_t, rows) -> None:
    rows_t.extend(batch.t)
    for name, values in batch.series.items():
        rows[name].extend(values)
