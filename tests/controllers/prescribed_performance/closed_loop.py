"""The PPC law in lockstep with the cable-arm simulator (the device model driven directly: two 1 ms physics
ticks per 2 ms control period, the command of a period computed from the readings at its start)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.prescribed_performance import ArmModel, PpcInputs, PpcParams, initial_state, step
from devices.node.model import Actuation
from devices.sim.kinds import SimOptions, build_model

DT = 0.002
PHYSICS_DT = 0.001


def arm_from_model(model: dict) -> ArmModel:
    return ArmModel(**{k: float(model[k]) for k in ("l1", "l2", "m1", "lc1", "I1", "m2", "lc2", "I2", "g0")})


@dataclass
class Run:
    t: np.ndarray
    e: np.ndarray  # (n, 2) m
    bound: np.ndarray  # (n,) m
    K: np.ndarray
    D: np.ndarray
    K_a: np.ndarray
    D_a: np.ndarray
    torque: np.ndarray
    tank: np.ndarray
    tank_active: np.ndarray
    violation: np.ndarray
    phi: np.ndarray
    mode: list
    true_error: np.ndarray  # (n,) m, noise-free handle error

    def after(self, t0: float) -> np.ndarray:
        return self.t >= t0


def run(seconds: float, patient: str = "moderate", schedule: str = "ppc", use_activation: bool = False,
        **overrides) -> Run:
    device = build_model("cable_arm", SimOptions(patient=patient, schedule=schedule, seed=1))
    info = device.describe()
    params = PpcParams(arm=arm_from_model(info.model), torque_max_1=info.torque_max[0],
                       torque_max_2=info.torque_max[1], **overrides)
    state = initial_state(params)
    device.on_activate()
    log: dict[str, list] = {k: [] for k in Run.__dataclass_fields__}
    n = int(round(seconds / DT))
    for i in range(n):
        meas = device.measure()
        q_ref, qd_ref = device.reference()
        act = device.outputs.activation[:2] if use_activation else None
        out, state = step(params, state, PpcInputs(tuple(meas.q), tuple(meas.qd), tuple(q_ref), tuple(qd_ref),
                                                  activation=act), DT)
        for _ in range(int(round(DT / PHYSICS_DT))):
            device.step(Actuation(motor_torque=out.torque, compliant=False), PHYSICS_DT)
        truth = device.outputs
        log["t"].append(i * DT)
        log["e"].append(out.e)
        log["bound"].append(out.bound[0])
        log["K"].append(out.K)
        log["D"].append(out.D)
        log["K_a"].append(out.K_a)
        log["D_a"].append(out.D_a)
        log["torque"].append(out.torque)
        log["tank"].append(out.tank)
        log["tank_active"].append(out.tank_active)
        log["violation"].append(out.bound_violation)
        log["phi"].append(out.phi)
        log["mode"].append(out.mode)
        log["true_error"].append(float(np.hypot(truth.handle[0] - truth.handle_ref[0],
                                                truth.handle[1] - truth.handle_ref[1])))
    return Run(**{k: (v if k == "mode" else np.asarray(v)) for k, v in log.items()})
