"""The template device model: the DeviceNode's interface on one side, a :class:`HardwareLink` on the other.

Copy ``devices/adapters/template/`` to ``devices/adapters/<your_device>/``, write your link (``link.py``),
adjust ``describe`` (kind, command interfaces, nominal model) and keep the rest: it already obeys the
node's rules.

What the node does, and what is left here:

- lifecycle and watchdog are the node's: while the device is not active, or in a protective stop or
  E-stop, ``step`` receives ``Actuation.safe`` (compliant) and writes it — the drives go compliant within
  one physics tick of the stop. Torques and stiffness arrive already clipped to ``describe``'s limits.
- the hardware's own timeout (see ``link.py``) covers a dead or hung process. When it fires while the
  device was driving, ``measure`` asks the node for a protective stop, so that the bus and the runtime
  learn it and a later command cannot silently resume.
- the E-stop input: ``measure`` copies the button into ``estop_input``; the node then latches ``estop``
  and refuses ``reset`` while it is pressed. ``step`` writes compliant from the reading that saw it on,
  whatever the node passes.

The protective-stop request goes through ``attach(node.control)``: the model is built before its node.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from devices.adapters.template.link import HardwareLink, Reading, SetPoint
from devices.node.model import Actuation, DeviceModel, Measurement, ModelDescription

log = logging.getLogger("devices.adapters.template")


class TemplateDevice(DeviceModel):
    def __init__(self, link: HardwareLink, kind: str = "template"):
        self.link = link
        self.kind = kind
        self.limits = link.open()  # configure: the limits come from the hardware itself
        self.dof = len(self.limits.joint_names)
        self._control: Callable[[str, str], object] | None = None
        self._driving = False  # the last write applied torque / stiffness (was not compliant)
        self._hold_compliant = False  # the last reading showed the E-stop or the hardware fallback
        self._compliant = SetPoint(torque=(0.0,) * self.dof, stiffness=tuple(self.limits.stiffness_min),
                                   compliant=True)

    def attach(self, control: Callable[[str, str], object]) -> None:
        """Where stop requests go: ``node.control`` (op, reason)."""
        self._control = control

    def describe(self) -> ModelDescription:
        limits = self.limits
        interfaces = ["motor_torque"] + (["stiffness"] if limits.stiffness_min else [])
        return ModelDescription(
            kind=self.kind, dof=self.dof, joint_names=list(limits.joint_names), joint_min=list(limits.joint_min),
            joint_max=list(limits.joint_max), velocity_max=list(limits.velocity_max),
            torque_max=list(limits.torque_max), stiffness_min=list(limits.stiffness_min),
            stiffness_max=list(limits.stiffness_max), command_interfaces=interfaces,
            model=dict(limits.model),  # what you identified on the device (SI): model-based controllers read it
            description=f"{self.kind} device on a {type(self.link).__name__}: torque (and stiffness) set-points "
                        f"written every physics tick; compliant whenever the node is not active",
            extra={"link": type(self.link).__name__, "hardware_timeout_s": limits.hardware_timeout_s})

    def step(self, actuation: Actuation, dt: float) -> None:
        """Write one set-point: compliant when the node says so or the hardware is stopped."""
        if actuation.compliant or self._hold_compliant:
            setpoint = self._compliant
        else:
            setpoint = SetPoint(torque=actuation.motor_torque or (0.0,) * self.dof,
                                stiffness=actuation.stiffness, compliant=False)
        self.link.write(setpoint)
        self._driving = not setpoint.compliant

    def measure(self) -> Measurement:
        reading = self.link.read()
        self._check(reading)
        return Measurement(q=list(reading.q), qd=list(reading.qd), stiffness=list(reading.stiffness),
                           interaction=list(reading.torque))

    def close(self) -> None:
        """Leave the hardware compliant and release it (the CLI calls this on the way out)."""
        self.link.close()

    def _check(self, reading: Reading) -> None:
        self.estop_input = reading.estop  # the node latches estop from its next tick on
        self._hold_compliant = reading.estop or reading.fallback
        if reading.fallback and self._driving:
            reason = "the hardware's own timeout made the drives compliant (set-points came too late)"
            if self._control is None:  # not attached: step still holds the drives compliant
                log.warning("protective stop needed (%s) but no node is attached", reason)
            else:
                self._control("protective_stop", reason)
