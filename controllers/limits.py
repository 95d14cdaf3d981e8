"""The device's limits on a controller's parameters: one contract, checked by the runtime when it builds or
changes a session (``controllers.runtime.bindings``) and by the backend when it saves a preset.

A *device limit* ties a parameter of a law to a field of the device's ``info`` (``DeviceInfo``): the law may
ask for less than the device allows, never more (nothing is clipped silently). A limit the device does not
state (an empty list, or 0) bounds nothing. When the user leaves such a parameter out, the runtime fills in
the device's own value (what :func:`check_device_limits` returns).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from devices.protocol import DeviceInfo

from .params import ParameterError

TOLERANCE = 1e-9  # a value equal to the bound, up to rounding, is within it


@dataclass(frozen=True)
class DeviceLimit:
    """Parameter ``parameter`` of the law must stay on the safe side of ``info.<field>[joint]``."""

    parameter: str
    field: Literal["torque_max", "stiffness_max", "stiffness_min"]
    joint: int = 0


# controller name → the parameters bounded by the device (controllers.registry names the controllers)
DEVICE_LIMITS: dict[str, tuple[DeviceLimit, ...]] = {
    "tpi": (DeviceLimit("k_max", "stiffness_max"), DeviceLimit("sigma_min", "stiffness_min"),
            DeviceLimit("torque_max", "torque_max")),
    "stiffness_mapping": (DeviceLimit("torque_max_1", "torque_max", 0), DeviceLimit("torque_max_2", "torque_max", 1)),
    "prescribed_performance": (DeviceLimit("torque_max_1", "torque_max", 0),
                               DeviceLimit("torque_max_2", "torque_max", 1)),
}


def _bound(limit: DeviceLimit, info: DeviceInfo) -> float | None:
    values = getattr(info, limit.field)
    if limit.joint >= len(values) or not values[limit.joint]:
        return None
    return float(values[limit.joint])


def _refusal(limit: DeviceLimit, value: float, bound: float, info: DeviceInfo) -> str:
    name = limit.parameter
    if limit.field == "torque_max":
        joint = info.joint_names[limit.joint] if limit.joint < len(info.joint_names) else f"joint {limit.joint}"
        return f"{name} = {value:g} is above the device's torque limit {bound:g} (N·m) of {joint}"
    if limit.field == "stiffness_max":
        return f"{name} = {value:g} is above the device's maximum stiffness {bound:g} (N·m/rad)"
    return f"{name} = {value:g} is below the device's minimum stiffness {bound:g} (N·m/rad)"


def check_device_limits(controller: str, params: Mapping[str, Any], info: DeviceInfo) -> dict[str, float]:
    """Refuse (``ParameterError`` naming the parameter and the bound) the first value of ``params`` beyond
    the device's limits; return the device's value of every parameter it bounds (``{"k_max": 119.49, …}``).

    Pure: no I/O, ``params`` unchanged. Values that are not numbers are left to the schema's check.
    """
    bounds: dict[str, float] = {}
    for limit in DEVICE_LIMITS.get(controller, ()):
        bound = _bound(limit, info)
        if bound is None:
            continue
        value = params.get(limit.parameter)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            beyond = value < bound - TOLERANCE if limit.field == "stiffness_min" else value > bound + TOLERANCE
            if beyond:
                raise ParameterError(_refusal(limit, value, bound, info), parameter=limit.parameter)
        bounds[limit.parameter] = bound
    return bounds
