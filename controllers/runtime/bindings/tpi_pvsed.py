"""The TPI variable-stiffness law (``controllers.tpi``) on the PVSED elbow exoskeleton: bus messages → the
law's inputs → stiffness and motor-torque set-points and a telemetry row."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from controllers import tpi
from controllers.registry import REGISTRY
from devices.protocol import DeviceInfo, DeviceState, ReferenceState
from devices.protocol.columns import column_names

from .base import (
    NEUTRAL_A,
    BindingOutputs,
    Conditioner,
    ForcedModeField,
    check_emg_channels,
    fill_device_limits,
    fill_model,
    mvc_for,
)

GRAVITY = 9.81


class TpiOnPvsed(ForcedModeField):
    """The TPI variable-stiffness law (``controllers.tpi``) on the PVSED elbow exoskeleton."""

    name = "tpi"

    def __init__(self) -> None:
        self.column_names = column_names("tpi")
        self._activation: np.ndarray | None = None
        self._K_d = math.nan

    def make_params(self, user_params: dict[str, Any], info: DeviceInfo, patient: dict[str, Any]) -> tpi.TpiParams:
        """The user's parameters, validated against the registry's schema and then the device's limits;
        the patient's anthropometrics and the device's nominal model fill what the user did not set."""
        REGISTRY[self.name].make_params(user_params)  # the user's values alone: the error names their parameter
        values = dict(user_params)
        fill_device_limits(values, info, self.name)  # k_max, sigma_min and torque_max within the device's
        fill_model(values, info.model, ("J_j", "B_j", "J_1", "B_1"))
        if "J_j" in values:
            values.setdefault("M_m", values["J_j"])  # the admittance renders the link's own inertia
        if patient.get("mass_kg"):
            values.setdefault("body_mass_kg", float(patient["mass_kg"]))
        if patient.get("forearm_length_m"):
            values.setdefault("forearm_hand_length_m", float(patient["forearm_length_m"]))
        params = REGISTRY[self.name].make_params(values)
        if "gravity_torque" in info.model and "m_f" not in user_params:
            # the device's own m·g·l (link and forearm) replaces the anthropometric estimate in G_j
            params = dataclasses.replace(params, m_f=float(info.model["gravity_torque"]) / (GRAVITY * params.l_f))
        return params

    def initial_state(self, params: tpi.TpiParams) -> tpi.TpiState:
        return tpi.initial_state(params)

    def make_conditioner(self, info: DeviceInfo, patient: dict[str, Any]) -> Conditioner:
        check_emg_channels(info, 2, self.name)
        return Conditioner(info.emg_rate_hz, mvc_for(info, patient), float(patient.get("emg_shape_A", NEUTRAL_A)))

    def step(self, params: tpi.TpiParams, state: tpi.TpiState, device: DeviceState, reference: ReferenceState,
             activation: np.ndarray, dt: float) -> tuple[BindingOutputs, tpi.TpiState]:
        if activation is not self._activation:  # the muscle model runs once per sEMG block, not per tick
            self._activation = activation
            try:
                self._K_d = tpi.reference_stiffness(params, tuple(activation[:2]), reference.q[0])
            except ValueError:  # the muscle model refused an input outside its range: hold the last K_d
                if not math.isfinite(self._K_d):
                    self._K_d = params.K_d_min
        inputs = tpi.TpiInputs(theta_j=device.q[0], dtheta_j=device.qd[0], theta_1=device.motor_q[0],
                               dtheta_1=device.motor_qd[0], stiffness=device.stiffness[0],
                               theta_ref=reference.q[0], dtheta_ref=reference.qd[0], K_d=self._K_d,
                               interaction=device.interaction[0] if device.interaction else None)
        out, state = tpi.step(params, state, inputs, dt)
        interaction = device.interaction[0] if device.interaction else math.nan
        row = {
            "q_ref_0": reference.q[0], "q_0": device.q[0], "q_cmd_0": out.theta_compliant,
            "q_motor_0": device.motor_q[0], "stiffness_0": out.stiffness_setpoint, "stiffness_ref_0": out.K_d,
            "stiffness_measured_0": device.stiffness[0], "tpi": out.tpi, "tau_h_0": out.tau_h_hat,
            "tau_cmd_0": out.motor_torque, "tau_int_0": interaction,
            "emg_biceps": float(activation[0]), "emg_triceps": float(activation[1]),
        }
        setpoints = {"motor_torque": [out.motor_torque], "stiffness": [out.stiffness_setpoint]}
        return BindingOutputs(setpoints, row, out.mode), state

    def hold_command(self, params: tpi.TpiParams, device: DeviceState) -> dict[str, list[float]]:
        return {"motor_torque": [0.0], "stiffness": [params.sigma_min]}

    def compliant_setpoints(self, info: DeviceInfo) -> dict[str, list[float]]:
        return {"motor_torque": [0.0] * info.dof, "stiffness": list(info.stiffness_min)}
