"""A still 1-DOF arm: the joint state of devices that only bring sEMG (an amplifier, a raw EMG recording).

The bus contract needs at least one joint and a state every control period (a runtime paces its loop on
the states), so an EMG-only device reports one elbow that does not move: q constant (rad), qd = 0. It has
no actuator: ``torque_max`` is 0 N·m, no stiffness range, no command interface, and ``step`` ignores every
set-point.
"""

from __future__ import annotations

import math

from devices.node.model import Actuation, DeviceModel, Measurement, ModelDescription

STILL_ANGLE = math.radians(15.0)  # rad: the mock device's rest angle, inside every device's range
JOINT_MIN = 0.0  # rad
JOINT_MAX = math.radians(130.0)  # rad: the PVSED's range, so limits validate like a real elbow's
VELOCITY_MAX = 2.0 * math.pi  # rad/s


class StillArm(DeviceModel):
    """One elbow held at ``angle`` rad. ``kind``, ``description`` and ``extra`` go to the DeviceInfo."""

    def __init__(self, kind: str, description: str, angle: float = STILL_ANGLE, extra: dict | None = None):
        if not JOINT_MIN <= angle <= JOINT_MAX:
            raise ValueError(f"still angle {angle:g} rad is outside the elbow range "
                             f"{JOINT_MIN:g} … {JOINT_MAX:.4f} rad")
        self.kind = kind
        self.text = description
        self.angle = float(angle)
        self.extra = dict(extra or {})

    def describe(self) -> ModelDescription:
        return ModelDescription(
            kind=self.kind, dof=1, joint_names=["elbow"], joint_min=[JOINT_MIN], joint_max=[JOINT_MAX],
            velocity_max=[VELOCITY_MAX], torque_max=[0.0], command_interfaces=[], description=self.text,
            extra={"still_arm": True, **self.extra})

    def step(self, actuation: Actuation, dt: float) -> None:
        """Nothing to drive: the arm has no actuator, set-points are ignored."""

    def measure(self) -> Measurement:
        return Measurement(q=[self.angle], qd=[0.0])
