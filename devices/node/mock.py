"""A mock device model that echoes commands into its state — for testing the layers above without physics.

Per physics tick, per joint (``compliant`` actuation: no drive, the joint coasts to rest):
- a position set-point moves the joint there at once (qd = Δq/dt), clamped to the joint limits;
- otherwise the motor torque integrates trivially: J·q̈ = τ − B·q̇ (J = 1 kg·m², B = 1 N·m·s/rad,
  semi-implicit Euler), stopping at the joint limits;
- stiffness echoes the set-point (minimum while compliant); stiffness_actuator = stiffness;
- motor_q/motor_qd = q/qd; interaction = the applied motor torque.
No reference arm, no sEMG. Kind ``"mock"``; limits default to the PVSED's so runtimes validate the same way.
"""

from __future__ import annotations

import math

from devices.node.model import Actuation, DeviceModel, Measurement, ModelDescription

STIFFNESS_MIN = 16.95
STIFFNESS_MAX = 119.49


class MockDevice(DeviceModel):
    def __init__(self, dof: int = 1, inertia: float = 1.0, damping: float = 1.0,
                 joint_min: float = 0.0, joint_max: float = math.radians(130.0), q0: float = math.radians(15.0),
                 torque_max: float = 40.0, velocity_max: float = 2.0 * math.pi):
        self.dof = dof
        self.inertia = inertia
        self.damping = damping
        self.joint_min = joint_min
        self.joint_max = joint_max
        self.torque_max = torque_max
        self.velocity_max = velocity_max
        self.q = [q0] * dof
        self.qd = [0.0] * dof
        self.stiffness = [STIFFNESS_MIN] * dof
        self.torque = [0.0] * dof

    def describe(self) -> ModelDescription:
        names = ["elbow"] if self.dof == 1 else [f"joint{i}" for i in range(self.dof)]
        return ModelDescription(
            kind="mock", dof=self.dof, joint_names=names, joint_min=[self.joint_min] * self.dof,
            joint_max=[self.joint_max] * self.dof, velocity_max=[self.velocity_max] * self.dof,
            torque_max=[self.torque_max] * self.dof, stiffness_min=[STIFFNESS_MIN] * self.dof,
            stiffness_max=[STIFFNESS_MAX] * self.dof, command_interfaces=["motor_torque", "stiffness", "position"],
            model={"J_j": self.inertia, "B_j": self.damping, "J_1": 0.0, "B_1": 0.0, "gravity_torque": 0.0},
            description="mock device: echoes commands into its state (no physics)",
            extra={"mock": True})

    def step(self, actuation: Actuation, dt: float) -> None:
        for i in range(self.dof):
            torque = 0.0 if actuation.compliant or not actuation.motor_torque else actuation.motor_torque[i]
            self.torque[i] = torque
            self.stiffness[i] = (actuation.stiffness[i] if actuation.stiffness and not actuation.compliant
                                 else STIFFNESS_MIN)
            if actuation.position and not actuation.compliant:
                target = min(max(actuation.position[i], self.joint_min), self.joint_max)
                self.qd[i] = (target - self.q[i]) / dt
                self.q[i] = target
                continue
            qd = self.qd[i] + dt * (torque - self.damping * self.qd[i]) / self.inertia
            q = self.q[i] + dt * qd
            if q > self.joint_max or q < self.joint_min:
                q = min(max(q, self.joint_min), self.joint_max)
                qd = 0.0
            self.q[i], self.qd[i] = q, qd

    def measure(self) -> Measurement:
        return Measurement(q=list(self.q), qd=list(self.qd), motor_q=list(self.q), motor_qd=list(self.qd),
                           stiffness=list(self.stiffness), stiffness_actuator=list(self.stiffness),
                           interaction=list(self.torque))


def build(options) -> MockDevice:
    """Factory for ``python -m devices.sim mock`` (``devices.sim.kinds``); ``device_params`` may set ``dof``."""
    return MockDevice(dof=int(options.device_params.get("dof", 1)))
