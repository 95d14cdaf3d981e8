"""The healthy-limb stiffness mapping (``controllers.stiffness_mapping``) on the 2-DOF end-effector robot.

Channels: the device's first four sEMG channels are the healthy arm's, the next four the affected arm's
(biceps long, deltoid clavicular, triceps lateral, deltoid scapular), conditioned with the paper's 100 ms
moving RMS and normalised by MVC values of that envelope (``info.extra["emg_mvc_rms_mV"]`` unless the
patient has a calibration). The task trajectory X_d is the device's healthy-arm reference (joint space)
through the law's forward kinematics; its acceleration, which the bus does not carry, is the difference
of X_d' over one period, low-passed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from controllers import stiffness_mapping as mapping
from controllers.registry import REGISTRY
from controllers.stiffness_mapping import arm as kin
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

ARM_KEYS = ("L1", "L2", "m1", "m2", "lc1", "lc2", "I1", "I2")
ACCEL_FILTER_HZ = 20.0  # the reference's acceleration by difference: smooth a 1 kHz encoder's quantisation
HOLD_DAMPING = 2.0  # N·m·s/rad: what a paused session leaves in the joints (a horizontal plane: no gravity)


class MappingOnEndEffector(ForcedModeField):
    name = "stiffness_mapping"

    def __init__(self) -> None:
        self.column_names = column_names(self.name)
        self._emg_columns = [name for name in self.column_names if name.startswith("emg_")]
        self._xd_prev: tuple[float, float] | None = None
        self._xdd = (0.0, 0.0)

    def make_params(self, user_params: dict[str, Any], info: DeviceInfo,
                    patient: dict[str, Any]) -> mapping.MappingParams:
        """The user's values checked alone first (the error names their parameter), then the device's nominal
        arm, relaxed endpoint stiffness and torque limits fill the rest."""
        REGISTRY[self.name].make_params(user_params)
        values = dict(user_params)
        fill_model(values, info.model, ARM_KEYS)
        if "endpoint_mass_x" in info.model and "endpoint_mass_y" in info.model:
            values.setdefault("endpoint_mass", [float(info.model["endpoint_mass_x"]), float(info.model["endpoint_mass_y"])])
        k0 = info.extra.get("K_end0")
        if k0 and len(k0) >= 2:
            values.setdefault("K_end0", [float(k0[0]), float(k0[1])])
        fill_device_limits(values, info, self.name)
        return REGISTRY[self.name].make_params(values)

    def initial_state(self, params: mapping.MappingParams) -> mapping.MappingState:
        self._xd_prev, self._xdd = None, (0.0, 0.0)
        return mapping.initial_state(params)

    def make_conditioner(self, info: DeviceInfo, patient: dict[str, Any]) -> Conditioner:
        check_emg_channels(info, 8, self.name)
        return Conditioner(info.emg_rate_hz, mvc_for(info, patient, "emg_mvc_rms_mV"),
                           float(patient.get("emg_shape_A", NEUTRAL_A)), method="rms", rms_window_s=0.1)

    def _acceleration(self, xd: tuple[float, float], dt: float) -> tuple[float, float]:
        if self._xd_prev is not None:
            a = -math.expm1(-2.0 * math.pi * ACCEL_FILTER_HZ * dt)
            raw = ((xd[0] - self._xd_prev[0]) / dt, (xd[1] - self._xd_prev[1]) / dt)
            self._xdd = (self._xdd[0] + a * (raw[0] - self._xdd[0]), self._xdd[1] + a * (raw[1] - self._xdd[1]))
        self._xd_prev = xd
        return self._xdd

    def step(self, params: mapping.MappingParams, state: mapping.MappingState, device: DeviceState,
             reference: ReferenceState, activation: np.ndarray,
             dt: float) -> tuple[BindingOutputs, mapping.MappingState]:
        q = (device.q[0], device.q[1])
        x_d, xd_d = mapping.task_reference(params, (reference.q[0], reference.q[1]),
                                           (reference.qd[0], reference.qd[1]))
        force = (device.interaction[0], device.interaction[1]) if len(device.interaction) >= 2 else (0.0, 0.0)
        inputs = mapping.MappingInputs(q=q, qd=(device.qd[0], device.qd[1]), x_d=x_d, xd_d=xd_d,
                                       xdd_d=self._acceleration(xd_d, dt), force=force,
                                       activity_healthy=tuple(activation[:4].tolist()),
                                       activity_affected=tuple(activation[4:8].tolist()))
        out, state = mapping.step(params, state, inputs, dt)
        arm = params.arm
        x, y = kin.forward(arm, q[0], q[1])
        tau_h = kin.joint_torque(arm, q[0], q[1], force[0], force[1])
        row = {
            "q_ref_0": reference.q[0], "q_ref_1": reference.q[1], "q_0": q[0], "q_1": q[1],
            "q_cmd_0": out.q_r[0], "q_cmd_1": out.q_r[1],
            "stiffness_0": out.K_d[0], "stiffness_1": out.K_d[1],
            "stiffness_ref_0": out.K_end_healthy[0], "stiffness_ref_1": out.K_end_healthy[1],
            "stiffness_affected_0": out.K_end_affected[0], "stiffness_affected_1": out.K_end_affected[1],
            "share": out.share, "tau_h_0": tau_h[0], "tau_h_1": tau_h[1],
            "tau_cmd_0": out.torque[0], "tau_cmd_1": out.torque[1],
            "x": x, "y": y, "x_ref": x_d[0], "y_ref": x_d[1], "x_cmd": out.x_r[0], "y_cmd": out.x_r[1],
            "force_x": force[0], "force_y": force[1],
        }
        for name, value in zip(self._emg_columns, activation):
            row[name] = float(value)
        return BindingOutputs({"motor_torque": list(out.torque)}, row, out.mode), state

    def hold_command(self, params: mapping.MappingParams, device: DeviceState) -> dict[str, list[float]]:
        return {"motor_torque": [-HOLD_DAMPING * v for v in device.qd[:2]]}

    def compliant_setpoints(self, info: DeviceInfo) -> dict[str, list[float]]:
        return {"motor_torque": [0.0] * info.dof}
