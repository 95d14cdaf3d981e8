"""The interface between the device node and a device model (simulator, mock or hardware adapter).

The node owns the clock, the lifecycle, the watchdog and the bus; the model owns physics or hardware I/O.
Every control period the node calls ``measure()`` (and ``reference()``), then ``step(actuation, dt)`` once
per physics tick, then ``read_emg(block)``. The node has already made the actuation safe: while the
device is not active it passes ``Actuation.compliant(...)`` (zero torque, minimum stiffness); torques and
stiffness are clipped to the model's described limits. A model never sees a non-finite set-point.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Actuation:
    """Set-points for one physics tick, SI units, one value per DOF (empty = not commanded).

    motor_torque: N·m. stiffness: N·m/rad. position: rad (position-controlled devices).
    compliant: True while the device is not active or stopped — models must not drive the joint.
    """

    motor_torque: tuple[float, ...] = ()
    stiffness: tuple[float, ...] = ()
    position: tuple[float, ...] = ()
    compliant: bool = True

    @staticmethod
    def safe(dof: int, stiffness_min: list[float] | tuple[float, ...]) -> "Actuation":
        """The compliant actuation: zero motor torque, minimum stiffness, no position set-point."""
        return Actuation(motor_torque=(0.0,) * dof, stiffness=tuple(stiffness_min), position=(), compliant=True)


@dataclass(frozen=True)
class ModelDescription:
    """What a model tells the node for its DeviceInfo (see devices.protocol.messages.DeviceInfo)."""

    kind: str
    dof: int
    joint_names: list[str]
    joint_min: list[float]  # rad
    joint_max: list[float]  # rad
    velocity_max: list[float]  # rad/s
    torque_max: list[float]  # N·m
    stiffness_min: list[float] = field(default_factory=list)  # N·m/rad
    stiffness_max: list[float] = field(default_factory=list)
    emg_channels: list[str] = field(default_factory=list)
    emg_rate_hz: float = 0.0
    command_interfaces: list[str] = field(default_factory=list)
    model: dict[str, float] = field(default_factory=dict)
    description: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Measurement:
    """One sample of the device's sensors (lists, one entry per DOF, SI units as in DeviceState)."""

    q: list[float]
    qd: list[float]
    motor_q: list[float] = field(default_factory=list)
    motor_qd: list[float] = field(default_factory=list)
    stiffness: list[float] = field(default_factory=list)
    stiffness_actuator: list[float] = field(default_factory=list)
    interaction: list[float] = field(default_factory=list)


class DeviceModel(ABC):
    """Base of every model the node can run. Subclasses keep their own (mutable) current state.

    ``estop_input``: the state of the device's hardware E-stop button (True = pressed). A hardware adapter
    sets it from its input line; a simulator's process sets it on SIGUSR1 (press) / SIGUSR2 (release). The
    node latches ``estop`` while it is pressed and refuses ``reset`` until it is released.
    """

    estop_input: bool = False

    @abstractmethod
    def describe(self) -> ModelDescription: ...

    @abstractmethod
    def step(self, actuation: Actuation, dt: float) -> None:
        """Advance by one physics tick of ``dt`` s with ``actuation`` held."""

    @abstractmethod
    def measure(self) -> Measurement:
        """The sensors now (at the node's current device time)."""

    def configure(self, config: dict[str, Any]) -> None:
        """Apply options while the device is inactive (called in the tick thread). Raise ValueError with a
        message naming the bad option; the node answers it as the refusal. Default: nothing to configure."""
        raise ValueError(f"this device ({self.describe().kind}) has no configuration options")

    def on_activate(self) -> None:
        """The device has just become active (a session starts): called in the tick thread before the next
        physics tick. Simulators restart their virtual patient's task and fatigue here, so that session
        time 0 is the activation, whenever the process started."""

    def reference(self) -> tuple[list[float], list[float]] | None:
        """The healthy arm's sensors (q rad, qd rad/s) for bilateral training, or None."""
        return None

    def read_emg(self, block: int) -> list[tuple[float, np.ndarray]]:
        """Complete raw sEMG blocks of ``block`` samples not read yet: [(t0 s, samples (channels, block) mV)]."""
        return []
