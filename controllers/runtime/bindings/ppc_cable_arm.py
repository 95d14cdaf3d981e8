"""The JSI adaptive impedance with prescribed performance (``controllers.prescribed_performance``) on the
2-DOF cable-driven arm.

Channels: the device's first two sEMG channels are the affected arm's biceps and triceps (the JSI's
inputs, conditioned with the paper's pipeline); the deltoids are recorded, not used by the law. φ is
computed once per sEMG block at the measured elbow angle, as the TPI binding does with K_d (the muscle
model is the costly part of a tick), and held between blocks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from controllers import prescribed_performance as ppc
from controllers.prescribed_performance import arm as kin
from controllers.prescribed_performance.jsi import joint_strength_index
from controllers.registry import REGISTRY
from devices.protocol import DeviceInfo, DeviceState, ReferenceState
from devices.protocol.columns import column_names

from .base import (
    NEUTRAL_A,
    BindingOutputs,
    Conditioner,
    ForcedModeField,
    check_emg_channels,
    fill_model,
    fill_device_limits,
    mvc_for,
)

ARM_KEYS = ("l1", "l2", "m1", "lc1", "I1", "m2", "lc2", "I2", "g0")
HOLD_DAMPING = 2.0  # N·m·s/rad: a paused session holds the arm against gravity and damps it


class PpcOnCableArm(ForcedModeField):
    name = "prescribed_performance"

    def __init__(self) -> None:
        self.column_names = column_names(self.name)
        self._emg_columns = [name for name in self.column_names if name.startswith("emg_")]
        self._activation: np.ndarray | None = None
        self._phi: float | None = None

    def make_params(self, user_params: dict[str, Any], info: DeviceInfo, patient: dict[str, Any]) -> ppc.PpcParams:
        """The user's values checked alone first, then the device's arm model and torque limits and the
        patient's anthropometrics (else the device's subject) fill the rest."""
        REGISTRY[self.name].make_params(user_params)
        values = dict(user_params)
        fill_model(values, info.model, ARM_KEYS)
        fill_device_limits(values, info, self.name)
        mass = patient.get("mass_kg") or info.extra.get("body_mass_kg")
        length = patient.get("forearm_length_m") or info.extra.get("forearm_hand_length_m")
        if mass:
            values.setdefault("body_mass_kg", float(mass))
        if length:
            values.setdefault("forearm_hand_length_m", float(length))
        return REGISTRY[self.name].make_params(values)

    def initial_state(self, params: ppc.PpcParams) -> ppc.PpcState:
        self._activation, self._phi = None, None
        return ppc.initial_state(params)

    def make_conditioner(self, info: DeviceInfo, patient: dict[str, Any]) -> Conditioner:
        check_emg_channels(info, 2, self.name)
        return Conditioner(info.emg_rate_hz, mvc_for(info, patient), float(patient.get("emg_shape_A", NEUTRAL_A)))

    def step(self, params: ppc.PpcParams, state: ppc.PpcState, device: DeviceState, reference: ReferenceState,
             activation: np.ndarray, dt: float) -> tuple[BindingOutputs, ppc.PpcState]:
        q, qd = (device.q[0], device.q[1]), (device.qd[0], device.qd[1])
        if activation is not self._activation and len(activation) >= 2:
            self._activation = activation
            phi = joint_strength_index(params.elbow, activation[:2], q[1], params.jsi_median_torque, params.jsi_beta)
            self._phi = phi if phi is not None else self._phi  # the model failing holds the last φ
        inputs = ppc.PpcInputs(q=q, qd=qd, q_ref=(reference.q[0], reference.q[1]),
                               qd_ref=(reference.qd[0], reference.qd[1]), phi=self._phi)
        out, state = ppc.step(params, state, inputs, dt)
        nan = float("nan")
        row = {
            "q_ref_0": reference.q[0], "q_ref_1": reference.q[1], "q_0": q[0], "q_1": q[1],
            "q_cmd_0": reference.q[0], "q_cmd_1": reference.q[1],
            "stiffness_0": out.K[0], "stiffness_1": out.K[1],
            "stiffness_ref_0": params.K_d_x, "stiffness_ref_1": params.K_d_y,
            "damping_0": out.D[0], "damping_1": out.D[1], "jsi_0": out.phi, "jsi_1": out.phi,
            "err_0": out.e[0], "err_1": out.e[1], "bound_0": out.bound[0], "bound_1": out.bound[1],
            "tank": out.tank, "tau_h_0": nan, "tau_h_1": nan, "tau_cmd_0": out.torque[0], "tau_cmd_1": out.torque[1],
            "x": out.x[0], "y": out.x[1], "x_ref": out.x_d[0], "y_ref": out.x_d[1],
        }
        for name, value in zip(self._emg_columns, activation):
            row[name] = float(value)
        return BindingOutputs({"motor_torque": list(out.torque)}, row, out.mode), state

    def hold_command(self, params: ppc.PpcParams, device: DeviceState) -> dict[str, list[float]]:
        """Gravity compensation of the arm model and a little damping: a paused arm neither drops nor moves."""
        _, _, g = kin.joint_dynamics(params.arm, device.q[:2], device.qd[:2])
        limits = params.torque_max
        torque = [float(np.clip(g[i] - HOLD_DAMPING * device.qd[i], -limits[i], limits[i])) for i in range(2)]
        return {"motor_torque": torque}

    def compliant_setpoints(self, info: DeviceInfo) -> dict[str, list[float]]:
        return {"motor_torque": [0.0] * info.dof}
