"""The runtime's safety supervisor: the last check between a controller's output and the device.

It refuses non-finite numbers (→ protective stop), faults when a joint leaves the intersection of the
device's limits and the patient's range of motion, saturates set-points at the device's limits and
slew-limits stiffness and torque, so no law, parameter change or forced mode can step either (both are
counted, never silent: ``saturations`` and ``rate_limited`` are reported in the runtime's status). The
slew limits sit above what the laws' own ramps ask for (TPI ramps K at 200 N·m/rad/s), so they only act
on a step the law should not have made. The E-stop does not pass through here: it goes straight to the
device (docs/safety.md).
"""

from __future__ import annotations

import math
from typing import Any

from devices.protocol import DeviceInfo, DeviceState

ROM_MARGIN_RAD = math.radians(5.0)  # tolerance beyond the range of motion before the session faults
STIFFNESS_SLEW_RANGES_PER_S = 2.0  # the device's whole stiffness range in 0.5 s at most
TORQUE_SLEW_LIMITS_PER_S = 200.0  # 0 → the device's torque limit in 5 ms at most


def _per_joint(value: Any, joint_names: list[str]) -> list[float | None]:
    """A patient's range-of-motion bound per joint: one number is the elbow's (the patient record's
    anatomical elbow flexion), a list gives one per joint (None: no patient bound)."""
    if value is None:
        return [None] * len(joint_names)
    if isinstance(value, (int, float)):
        return [float(value) if name == "elbow" else None for name in joint_names]
    values = [None if v is None else float(v) for v in list(value)[: len(joint_names)]]
    return values + [None] * (len(joint_names) - len(values))


class Supervisor:
    def __init__(self, info: DeviceInfo, patient: dict[str, Any]):
        self.info = info
        self.q_min = list(info.joint_min)
        self.q_max = list(info.joint_max)
        for i, (low, high) in enumerate(zip(_per_joint(patient.get("rom_min_rad"), info.joint_names),
                                            _per_joint(patient.get("rom_max_rad"), info.joint_names))):
            if low is not None:
                self.q_min[i] = max(self.q_min[i], low)
            if high is not None:
                self.q_max[i] = min(self.q_max[i], high)
            if self.q_min[i] >= self.q_max[i]:
                raise ValueError(f"the patient's range of motion for {info.joint_names[i]} does not overlap the "
                                 f"device's {math.degrees(info.joint_min[i]):.0f}…"
                                 f"{math.degrees(info.joint_max[i]):.0f}°")
        dt = 1.0 / info.rate_hz
        self._stiffness_step = [STIFFNESS_SLEW_RANGES_PER_S * (hi - lo) * dt
                                for lo, hi in zip(info.stiffness_min, info.stiffness_max)]
        self._torque_step = [TORQUE_SLEW_LIMITS_PER_S * limit * dt for limit in info.torque_max]
        self._torque_min = [-limit for limit in info.torque_max]
        self._last: dict[str, list[float]] = {}  # the set-points sent last (the slew limits' start)
        self.saturations = 0
        self.rate_limited = 0

    def start_from(self, state: DeviceState) -> None:
        """Slew from what the device does now: its measured stiffness and zero torque."""
        self._last = {"stiffness": list(state.stiffness), "motor_torque": [0.0] * self.info.dof}

    def check(self, setpoints: dict[str, list[float]], row: dict[str, float],
              state: DeviceState) -> tuple[dict[str, list[float]], str]:
        """Return the set-points to send and a fault text ("" when all is well)."""
        for name, values in setpoints.items():
            if not math.isfinite(sum(values)):  # any NaN or inf makes the sum non-finite (one C loop per tick)
                return setpoints, f"controller produced a non-finite {name}; protective stop"
        values = row.values()
        if math.inf in values or -math.inf in values:  # NaN is allowed in a row: "not defined here"
            name = next(k for k, v in row.items() if isinstance(v, float) and math.isinf(v))
            return setpoints, f"controller produced an infinite {name}; protective stop"
        for i, q in enumerate(state.q):
            if q < self.q_min[i] - ROM_MARGIN_RAD or q > self.q_max[i] + ROM_MARGIN_RAD:
                return setpoints, (f"joint {self.info.joint_names[i]} at {math.degrees(q):.1f}° left its range "
                                   f"{math.degrees(self.q_min[i]):.1f}…{math.degrees(self.q_max[i]):.1f}°")
        safe = dict(setpoints)
        limited = False
        if "motor_torque" in safe:
            torque = self._saturate(safe["motor_torque"], self._torque_min, self.info.torque_max)
            safe["motor_torque"], hit = self._slew("motor_torque", torque, self._torque_step)
            limited = limited or hit
        if "stiffness" in safe and self.info.stiffness_max:
            stiffness = self._saturate(safe["stiffness"], self.info.stiffness_min, self.info.stiffness_max)
            safe["stiffness"], hit = self._slew("stiffness", stiffness, self._stiffness_step)
            limited = limited or hit
        self.rate_limited += limited
        return safe, ""

    def held(self, setpoints: dict[str, list[float]]) -> dict[str, list[float]]:
        """Set-points sent outside ``check`` (pause): slew-limited the same way, so a pause never steps."""
        safe = dict(setpoints)
        for name, step in (("motor_torque", self._torque_step), ("stiffness", self._stiffness_step)):
            if name in safe and step:
                safe[name], hit = self._slew(name, safe[name], step)
                self.rate_limited += hit
        return safe

    def _slew(self, name: str, values: list[float], steps: list[float]) -> tuple[list[float], bool]:
        last = self._last.get(name)
        if last is None or len(last) != len(values):
            self._last[name] = list(values)
            return values, False
        out = [min(max(v, p - s), p + s) for v, p, s in zip(values, last, steps)]
        self._last[name] = out
        return out, out != values

    def _saturate(self, values: list[float], low: list[float], high: list[float]) -> list[float]:
        out = [min(max(v, lo), hi) for v, lo, hi in zip(values, low, high)]
        if out != list(values):
            self.saturations += 1
        return out
