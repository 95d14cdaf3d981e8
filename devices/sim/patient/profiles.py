"""Impairment profiles and behaviour schedules of the virtual patient's affected arm (SCIENCE.md §6).

One table serves every simulator; each simulator turns a profile into torques on its own joints with the
helpers below (pure functions, no state but what is passed in). The numbers are our choice, graded so that
each step up in impairment needs clearly more assistance; none are fitted to patient data.

| profile  | impairment | delay  | tremor (per joint) | spasticity                 | fatigue rate (1/s @ 100 %) |
|----------|------------|--------|--------------------|----------------------------|----------------------------|
| healthy  | 0.0        | 0.05 s | —                  | —                          | 0                          |
| mild     | 0.25       | 0.10 s | 0.2 N·m, 5 Hz      | 0.3 N·m·s/rad > 0.3 rad/s  | 0.002                      |
| moderate | 0.5        | 0.20 s | 0.5 N·m, 5 Hz      | 0.8 N·m·s/rad > 0.2 rad/s  | 0.004                      |
| severe   | 0.8        | 0.30 s | 1.0 N·m, 4.5 Hz    | 2.0 N·m·s/rad > 0.1 rad/s  | 0.008                      |
| flaccid  | 1.0        | —      | —                  | — (hypotonic)              | 0                          |

Recovery rate 1/600 s⁻¹ and fatigue floor 0.3 for all. Strength = (1 − impairment)·F(t)·p(t) with F the
fatigue factor and p the participation of the behaviour schedule.

Schedules are ``((t_start_s, participation), …)`` in session time (from the device's activation):
participation 1 = trying to do the task, 0 = passive/relaxed (slacking in between).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Impairment:
    """The affected arm's impairment (units per joint of the simulator that uses it).

    impairment: 0 (healthy) … 1 (no voluntary torque). delay_s: lag of the intended motion behind the task.
    tremor_amplitude (N·m) at tremor_frequency_hz. spasticity (N·m·s/rad): resistance to stretch beyond
    spasticity_threshold (rad/s). fatigue_rate (1/s at 100 % effort), recovery_rate (1/s), fatigue_floor.
    """

    impairment: float = 0.5
    delay_s: float = 0.2
    tremor_amplitude: float = 0.0
    tremor_frequency_hz: float = 5.0
    spasticity: float = 0.0
    spasticity_threshold: float = 0.2
    fatigue_rate: float = 0.0
    recovery_rate: float = 1.0 / 600.0
    fatigue_floor: float = 0.3

    def __post_init__(self) -> None:
        if not 0.0 <= self.impairment <= 1.0:
            raise ValueError(f"impairment = {self.impairment} is not in [0, 1]")
        if self.delay_s < 0:
            raise ValueError(f"delay_s = {self.delay_s} must be ≥ 0")
        if not 0.0 <= self.fatigue_floor <= 1.0:
            raise ValueError(f"fatigue_floor = {self.fatigue_floor} is not in [0, 1]")


PROFILES: dict[str, Impairment] = {
    "healthy": Impairment(impairment=0.0, delay_s=0.05),
    "mild": Impairment(impairment=0.25, delay_s=0.10, tremor_amplitude=0.2, tremor_frequency_hz=5.0,
                       spasticity=0.3, spasticity_threshold=0.3, fatigue_rate=0.002),
    "moderate": Impairment(impairment=0.5, delay_s=0.20, tremor_amplitude=0.5, tremor_frequency_hz=5.0,
                           spasticity=0.8, spasticity_threshold=0.2, fatigue_rate=0.004),
    "severe": Impairment(impairment=0.8, delay_s=0.30, tremor_amplitude=1.0, tremor_frequency_hz=4.5,
                         spasticity=2.0, spasticity_threshold=0.1, fatigue_rate=0.008),
    "flaccid": Impairment(impairment=1.0, delay_s=0.0),
}

Schedule = tuple[tuple[float, float], ...]

SCHEDULES: dict[str, Schedule] = {
    "active": ((0.0, 1.0),),
    "passive": ((0.0, 0.0),),
    # the PPC paper's 100 s run: passive until 48 s (its trials start at 6 s), active 48–90 s, relaxed after
    "ppc": ((0.0, 0.0), (48.0, 1.0), (90.0, 0.0)),
    # active, then slacking (effort drops as the robot helps), then active again
    "slacking": ((0.0, 1.0), (30.0, 0.4), (60.0, 0.1), (90.0, 1.0)),
}


def impairment(profile: str, **overrides: float) -> Impairment:
    """The named profile with ``overrides`` (field=value) applied; a clear error for unknown names."""
    if profile not in PROFILES:
        raise ValueError(f"unknown patient profile {profile!r}; choose one of {', '.join(PROFILES)}")
    unknown = set(overrides) - set(Impairment.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown impairment parameter(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(Impairment.__dataclass_fields__)}")
    return replace(PROFILES[profile], **overrides)


def schedule(name: str) -> Schedule:
    if name not in SCHEDULES:
        raise ValueError(f"unknown behaviour schedule {name!r}; choose one of {', '.join(SCHEDULES)}")
    return SCHEDULES[name]


def participation(plan: Schedule, t: float) -> float:
    """p(t) of a schedule at session time t (s): the value of the last entry that has started (1 before)."""
    value = 1.0
    for start, p in plan:
        if t >= start:
            value = p
        else:
            break
    return value


def fatigue_step(imp: Impairment, fatigue: float, effort: float, dt: float) -> float:
    """dF/dt = −fatigue_rate·effort + recovery_rate·(1 − F), F kept in [fatigue_floor, 1]."""
    fatigue = fatigue + dt * (-imp.fatigue_rate * effort + imp.recovery_rate * (1.0 - fatigue))
    return min(max(fatigue, imp.fatigue_floor), 1.0)


def tremor_torque(imp: Impairment, t: float, phase: float) -> float:
    """A·sin(2π f t + φ) (N·m)."""
    return imp.tremor_amplitude * math.sin(2.0 * math.pi * imp.tremor_frequency_hz * t + phase)


def spastic_torque(imp: Impairment, stretch_velocity: float) -> float:
    """Velocity-dependent resistance b·max(v − v_th, 0) (N·m) to a stretch at ``stretch_velocity`` (rad/s,
    positive = the spastic muscle lengthens); the caller applies it against the stretch."""
    return imp.spasticity * max(stretch_velocity - imp.spasticity_threshold, 0.0)
