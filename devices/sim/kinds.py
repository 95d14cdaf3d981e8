"""The simulator kinds ``python -m devices.sim KIND`` can run, and the options every kind understands.

Each kind names a factory ``build(options: SimOptions) -> DeviceModel`` in its own package (imported on
demand, so one kind's dependencies never slow another's start) and its default control and physics rates.
"""

from __future__ import annotations

import functools
import importlib
from dataclasses import dataclass, field, replace
from typing import Any

from devices.node.model import DeviceModel
from devices.node.node import DeviceNode
from devices.protocol import DeviceInfo


@dataclass(frozen=True)
class SimOptions:
    """What a simulator is asked to be, common to every kind.

    patient: impairment profile (``devices.sim.patient.profiles.PROFILES``); schedule: behaviour schedule
    (``SCHEDULES``); load_kg: a load in the healthy hand (kg; the 1-DOF curl task); seed: the one seed of
    every random stream (None = fresh entropy); hum_mV / mains_hz: mains hum on the raw sEMG (mV, Hz);
    patient_params: overrides of the patient's fields by name (see each kind's docs); device_params: kind
    specific options (e.g. the PVSED's ``imu_rate_hz``).
    """

    patient: str = "moderate"
    schedule: str = "active"
    load_kg: float = 0.0
    seed: int | None = 0
    hum_mV: float = 0.0
    mains_hz: float = 50.0
    patient_params: dict[str, Any] = field(default_factory=dict)
    device_params: dict[str, Any] = field(default_factory=dict)


CONFIGURABLE = ("patient", "schedule", "load_kg", "patient_params", "hum_mV", "mains_hz")
"""The options a ``configure`` request may change on a running simulator (the seed and the kind's device
options are fixed for the life of the process)."""


def merge_options(options: SimOptions, config: dict[str, Any]) -> SimOptions:
    """``options`` with the fields of a ``configure`` request applied; ValueError names a bad field."""
    unknown = set(config) - set(CONFIGURABLE)
    if unknown:
        raise ValueError(f"unknown simulator option(s) {', '.join(sorted(unknown))}; "
                         f"configurable: {', '.join(CONFIGURABLE)}")
    changes: dict[str, Any] = {}
    for name, value in config.items():
        if name in ("patient", "schedule") and not isinstance(value, str):
            raise ValueError(f"{name} must be a name, got {value!r}")
        if name in ("load_kg", "hum_mV", "mains_hz"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name} must be a number, got {value!r}")
            value = float(value)
        if name == "patient_params" and not isinstance(value, dict):
            raise ValueError(f"patient_params must be a mapping of parameter names to values, got {value!r}")
        changes[name] = value
    return replace(options, **changes)


@dataclass(frozen=True)
class Kind:
    factory: str  # "package.module:function"
    rate_hz: float  # default control / state rate
    physics_rate_hz: float  # default physics rate
    summary: str


KINDS: dict[str, Kind] = {
    "pvsed": Kind("devices.sim.pvsed.device:build", 500.0, 1000.0,
                  "1-DOF elbow exoskeleton with a variable stiffness actuator (TPI paper)"),
    "end_effector": Kind("devices.sim.end_effector.device:build", 500.0, 1000.0,
                         "2-DOF planar end-effector robot with pneumatic swing cylinders (mapping paper)"),
    "cable_arm": Kind("devices.sim.cable_arm.device:build", 500.0, 1000.0,
                      "2-DOF cable-driven arm with a joint-torque interface (PPC paper)"),
    "mock": Kind("devices.node.mock:build", 500.0, 1000.0, "echoes commands into its state (no physics)"),
}


def kind(name: str) -> Kind:
    if name not in KINDS:
        raise ValueError(f"unknown device kind {name!r}; choose one of {', '.join(KINDS)}")
    return KINDS[name]


def build_model(name: str, options: SimOptions | None = None) -> DeviceModel:
    """The device model of kind ``name`` built from ``options``."""
    module, function = kind(name).factory.split(":")
    return getattr(importlib.import_module(module), function)(options or SimOptions())


def kind_for_device(entry: str) -> tuple[str, str]:
    """(device id, kind) of a configured device: ``"ID=KIND"``, or an id that starts with a kind's name
    (``pvsed-1``, ``end-effector-2``, ``cable-arm-1``; ``-`` and ``_`` alike)."""
    if "=" in entry:
        device_id, name = (part.strip() for part in entry.split("=", 1))
        kind(name)
        return device_id, name
    normalised = entry.replace("-", "_")
    matches = [name for name in KINDS if normalised.startswith(name)]
    if not matches:
        raise ValueError(f"cannot tell the kind of device {entry!r}: write it as {entry}=KIND with KIND one of "
                         f"{', '.join(KINDS)}")
    return entry, max(matches, key=len)


@functools.cache
def nominal_info(name: str) -> DeviceInfo:
    """The ``info`` a simulator of kind ``name`` answers with its default options (its nominal limits, model
    and channels), without a process or a bus: what a kind's device promises before any is online."""
    spec = kind(name)
    node = DeviceNode(build_model(name), f"{name.replace('_', '-')}-nominal", rate_hz=spec.rate_hz,
                      physics_rate_hz=spec.physics_rate_hz)
    return node.info
