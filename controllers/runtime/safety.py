"""The runtime's safety supervisor: the last check between a controller's output and the device.

It refuses non-finite numbers (→ protective stop), faults when the joint leaves the intersection of the
device's limits and the patient's range of motion, and saturates set-points at the device's limits
(saturation is counted, never silent: ``saturations`` is reported in the runtime's status).
"""

from __future__ import annotations

import math
from typing import Any

from devices.protocol import DeviceInfo, DeviceState

ROM_MARGIN_RAD = math.radians(5.0)  # tolerance beyond the range of motion before the session faults


class Supervisor:
    def __init__(self, info: DeviceInfo, patient: dict[str, Any]):
        self.info = info
        self.q_min = list(info.joint_min)
        self.q_max = list(info.joint_max)
        rom_min, rom_max = patient.get("rom_min_rad"), patient.get("rom_max_rad")
        if self.info.dof == 1 and rom_min is not None:
            self.q_min[0] = max(self.q_min[0], float(rom_min))
        if self.info.dof == 1 and rom_max is not None:
            self.q_max[0] = min(self.q_max[0], float(rom_max))
        self.saturations = 0

    def check(self, setpoints: dict[str, list[float]], row: dict[str, float],
              state: DeviceState) -> tuple[dict[str, list[float]], str]:
        """Return the set-points to send and a fault text ("" when all is well)."""
        for name, values in setpoints.items():
            if any(not math.isfinite(v) for v in values):
                return setpoints, f"controller produced a non-finite {name}; protective stop"
        for name, value in row.items():
            if isinstance(value, float) and math.isinf(value):
                return setpoints, f"controller produced an infinite {name}; protective stop"
        for i, q in enumerate(state.q):
            if q < self.q_min[i] - ROM_MARGIN_RAD or q > self.q_max[i] + ROM_MARGIN_RAD:
                return setpoints, (f"joint {self.info.joint_names[i]} at {math.degrees(q):.1f}° left its range "
                                   f"{math.degrees(self.q_min[i]):.1f}…{math.degrees(self.q_max[i]):.1f}°")
        safe = dict(setpoints)
        if "motor_torque" in safe:
            safe["motor_torque"] = self._saturate(safe["motor_torque"], [-t for t in self.info.torque_max],
                                                  self.info.torque_max)
        if "stiffness" in safe and self.info.stiffness_max:
            safe["stiffness"] = self._saturate(safe["stiffness"], self.info.stiffness_min, self.info.stiffness_max)
        return safe, ""

    def _saturate(self, values: list[float], low: list[float], high: list[float]) -> list[float]:
        out = [min(max(v, lo), hi) for v, lo, hi in zip(values, low, high)]
        if out != list(values):
            self.saturations += 1
        return out
