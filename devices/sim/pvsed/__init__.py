"""PVSED simulator: 1-DOF elbow exoskeleton with a variable stiffness actuator and a virtual patient.

- ``plant``: device dynamics (pure ``step(params, state, inputs, dt) -> (outputs, state)``), VSA curve;
- ``patient``: healthy arm (curls, activations) and affected arm (impairment → human torque τ_h);
- ``emg``: streaming synthetic raw sEMG and the full-activation envelope (``mvc_envelope``);
- ``sensors``: IMU (GY-25T-like) and encoder models;
- ``profiles``: named patients ("healthy", "mild", "moderate", "severe");
- ``sim``: the whole simulator as one pure step;
- ``device``: ``PvsedDevice``, the simulator as a device-node model.
"""

from devices.sim.pvsed.device import PvsedDevice
from devices.sim.pvsed.plant import STIFFNESS_MAX, STIFFNESS_MIN, THETA2_MAX
from devices.sim.pvsed.profiles import PROFILES

__all__ = ["PvsedDevice", "PROFILES", "STIFFNESS_MIN", "STIFFNESS_MAX", "THETA2_MAX"]
