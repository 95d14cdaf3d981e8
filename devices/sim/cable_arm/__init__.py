"""Cable-arm simulator: the 2-DOF (shoulder, elbow) cable-driven upper-limb robot of the PPC paper with a
virtual patient (SCIENCE.md §5, §6).

- ``anthropometry``: the patient's segments from height and body mass (Winter);
- ``kinematics``: forward / inverse kinematics and the Jacobian in the sagittal plane;
- ``dynamics``: two-link rigid-body dynamics M(q), C(q, q̇), g(q) and energies;
- ``cable``: the antagonistic pretensioned cable loop of one joint (tensions ≥ 0, friction);
- ``plant``: links + cables + motors as a pure ``step(params, state, inputs, dt)``;
- ``task``: the desired handle trajectory (approach, then an ellipse) and its joint reference;
- ``patient``: the affected arm's torques and muscle activations;
- ``sensors``: joint and motor encoders, velocity estimate;
- ``semg``: streaming raw sEMG of the affected arm (the shared ``devices.sim.patient.emg`` model);
- ``sim``: the whole simulator as one pure step;
- ``device``: ``CableArmDevice`` and its ``build(options)`` factory for the device node.
"""

from devices.sim.cable_arm.device import CableArmDevice, build
from devices.sim.cable_arm.patient import EMG_CHANNELS

__all__ = ["CableArmDevice", "EMG_CHANNELS", "build"]
