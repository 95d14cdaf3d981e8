"""The hardware link: the one place that talks to the drives and sensors. Copy this file and replace
``LoopbackLink`` with your transport (serial, CAN/CANopen, EtherCAT, a vendor SDK); keep the interface.

Units on this interface are SI, as on the bus: rad, rad/s, N·m, N·m/rad, s. Convert encoder counts, motor
currents, gear ratios and signs *inside* the link, so that nothing above it knows the hardware.

Safety — the node's watchdog is not enough on its own. The node puts the device in a protective stop and
writes compliant set-points when commands stop, but if the device process itself dies or hangs nobody
writes anything any more. The hardware must then fall back to compliant *by itself*: a drive-side
heartbeat/command timeout (CANopen heartbeat consumer, EtherCAT sync-manager watchdog, a firmware timer)
of a few control periods that cuts the assistive torque and releases the stiffness actuator. The
loopback link implements exactly that rule (``hardware_timeout_s``) so that it can be tested; configure
the real one in the drive and report it in ``Reading.fallback``.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass(frozen=True)
class LinkLimits:
    """What the hardware is, read once at ``open``: one entry per joint.

    joint_min / joint_max: rad (the mechanical end stops, or tighter software limits); velocity_max: rad/s
    (the node trips a protective stop above it while active); torque_max: N·m (absolute, the motor command
    limit); stiffness_min / stiffness_max: N·m/rad of a variable-stiffness actuator, empty without one;
    hardware_timeout_s: s, the drive-side timeout after which the hardware goes compliant by itself;
    model: the nominal plant for model-based controllers (e.g. J_j kg·m², B_j N·m·s/rad), empty if unknown.
    """

    joint_names: list[str]
    joint_min: list[float]
    joint_max: list[float]
    velocity_max: list[float]
    torque_max: list[float]
    stiffness_min: list[float]
    stiffness_max: list[float]
    hardware_timeout_s: float
    model: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class SetPoint:
    """What to apply until the next write. torque: N·m per joint; stiffness: N·m/rad per joint (empty
    without a VSA). compliant: no assistive torque and minimum stiffness, whatever the other fields say."""

    torque: tuple[float, ...]
    stiffness: tuple[float, ...] = ()
    compliant: bool = False


@dataclass(frozen=True)
class Reading:
    """The sensors now. t: hardware clock, s; q: rad; qd: rad/s; torque: measured interaction torque, N·m;
    stiffness: actual stiffness, N·m/rad (empty without a VSA); estop: the E-stop input is pressed;
    fallback: the hardware's own timeout holds the drives compliant (a write came too late)."""

    t: float
    q: tuple[float, ...]
    qd: tuple[float, ...]
    torque: tuple[float, ...]
    stiffness: tuple[float, ...] = ()
    estop: bool = False
    fallback: bool = False


class HardwareLink(ABC):
    @abstractmethod
    def open(self) -> LinkLimits:
        """Connect, check the firmware, enable the drives in a compliant state, return the limits.
        Real hardware: open the port/bus, read the identity, configure the drive-side timeout."""

    @abstractmethod
    def read(self) -> Reading:
        """Read every sensor once (called once per control period). Must not block longer than a fraction
        of the period: a late read delays the whole control loop."""

    @abstractmethod
    def write(self, setpoint: SetPoint) -> None:
        """Send the set-point (called once per physics tick). Every write also feeds the hardware's timeout."""

    @abstractmethod
    def close(self) -> None:
        """Leave the hardware safe: write compliant, disable the drives, release the port. Also called
        after a failure, so it must work from any state."""


class LoopbackLink(HardwareLink):
    """A link with no hardware behind it: the set-points come back as the joint's motion, so the template
    runs on the bus and its tests exercise every path.

    Per joint: J·q̈ = τ − B·q̇ (J = ``inertia`` kg·m², B = ``damping`` N·m·s/rad), integrated at 1 kHz on the
    link's own clock (``clock``, s: ``time.monotonic`` for real time; tests pass the node's device clock),
    stopping at the end stops. The measured torque is the applied torque, the actual stiffness is the
    set-point clipped to its range (minimum while compliant). No write for ``hardware_timeout_s`` → the
    link holds itself compliant (``fallback``) from then on, until a compliant set-point re-arms it: a
    stale torque is never resumed. ``press_estop`` / ``release_estop`` stand for the E-stop button.
    """

    STEP = 1e-3  # s, integration step

    def __init__(self, dof: int = 1, inertia: float = 0.05, damping: float = 0.5, q0: float = math.radians(15.0),
                 hardware_timeout_s: float = 0.05, clock: Callable[[], float] = time.monotonic):
        self.dof, self.inertia, self.damping = dof, inertia, damping
        self.hardware_timeout_s = hardware_timeout_s
        self.clock = clock
        self.limits = LinkLimits(
            joint_names=["elbow"] if dof == 1 else [f"joint{i}" for i in range(dof)],
            joint_min=[0.0] * dof, joint_max=[math.radians(130.0)] * dof, velocity_max=[2.0 * math.pi] * dof,
            torque_max=[10.0] * dof, stiffness_min=[5.0] * dof, stiffness_max=[100.0] * dof,
            hardware_timeout_s=hardware_timeout_s, model={"J_j": inertia, "B_j": damping})
        self.q, self.qd = [q0] * dof, [0.0] * dof
        self.applied = SetPoint(torque=(0.0,) * dof, compliant=True)
        self.is_open = False
        self.fallback = False
        self.estop = False
        self._t = 0.0  # link time integrated up to, s
        self._last_write = 0.0

    def open(self) -> LinkLimits:
        if self.is_open:
            raise RuntimeError("link already open")
        self._t = self._last_write = self.clock()
        self.applied = SetPoint(torque=(0.0,) * self.dof, compliant=True)  # drives enabled compliant
        self.fallback = False
        self.is_open = True
        return self.limits

    def read(self) -> Reading:
        self._require_open()
        self._advance(self.clock())
        return Reading(t=self._t, q=tuple(self.q), qd=tuple(self.qd), torque=self._torque(),
                       stiffness=self._stiffness(), estop=self.estop, fallback=self.fallback)

    def write(self, setpoint: SetPoint) -> None:
        self._require_open()
        for name, values in (("torque", setpoint.torque), ("stiffness", setpoint.stiffness)):
            if values and len(values) != self.dof:
                raise ValueError(f"{name} has {len(values)} values for {self.dof} joints")
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"{name} set-point is not finite")
        now = self.clock()
        self._advance(now)
        self._last_write = now
        if self.fallback and not setpoint.compliant:
            return  # latched compliant: only a compliant set-point re-arms
        self.fallback = False
        self.applied = setpoint

    def close(self) -> None:
        if self.is_open:
            self._advance(self.clock())
        self.applied = SetPoint(torque=(0.0,) * self.dof, compliant=True)
        self.is_open = False

    def press_estop(self) -> None:
        self.estop = True

    def release_estop(self) -> None:
        self.estop = False

    # --- the simulated joint ---------------------------------------------------------------------------

    def _require_open(self) -> None:
        if not self.is_open:
            raise RuntimeError("link is not open")

    def _torque(self) -> tuple[float, ...]:
        if self.applied.compliant or self.fallback or self.estop or not self.applied.torque:
            return (0.0,) * self.dof
        return tuple(min(max(t, -m), m) for t, m in zip(self.applied.torque, self.limits.torque_max))

    def _stiffness(self) -> tuple[float, ...]:
        lo, hi = self.limits.stiffness_min, self.limits.stiffness_max
        if self.applied.compliant or self.fallback or self.estop or not self.applied.stiffness:
            return tuple(lo)
        return tuple(min(max(k, a), b) for k, a, b in zip(self.applied.stiffness, lo, hi))

    def _advance(self, now: float) -> None:
        # after a stall of more than a second the joint has long come to rest: do not integrate the gap
        self._t = max(self._t, now - 1.0)
        while self._t + self.STEP <= now + 1e-12:
            if not self.fallback and self._t + self.STEP - self._last_write > self.hardware_timeout_s + 1e-12:
                self.fallback = True  # the drive-side timeout: no write for too long
            torque = self._torque()
            for i in range(self.dof):
                qd = self.qd[i] + self.STEP * (torque[i] - self.damping * self.qd[i]) / self.inertia
                q = self.q[i] + self.STEP * qd
                lo, hi = self.limits.joint_min[i], self.limits.joint_max[i]
                if not lo <= q <= hi:
                    q, qd = min(max(q, lo), hi), 0.0
                self.q[i], self.qd[i] = q, qd
            self._t += self.STEP
