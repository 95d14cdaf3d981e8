"""End-effector simulator: the 2-DOF planar pneumatic rehabilitation robot of the Mapping paper (SCIENCE.md §4)
with a virtual patient (§6).

- ``kinematics``: forward/inverse kinematics and the Jacobian of the two-link arm;
- ``plant``: rigid-body dynamics (M, C, viscous friction, joint stops) with the handle's endpoint mass;
- ``friction``: stick–slip (Stribeck) dry friction as an exact velocity-level impulse;
- ``pneumatic``: swing cylinders, torque command → chamber pressure lag → torque, supply saturation;
- ``task``: the circle the hands draw;
- ``muscles``: the paper's EMG → force / stiffness model and the healthy arm's activities;
- ``patient``: the affected arm holding the handle (impedance, impairment, tremor, spasticity, fatigue);
- ``sensors``: encoders, velocity estimate, 3-axis handle force sensor;
- ``sim``: the whole simulator as one pure step; ``config``: parameters from profile, schedule, options;
- ``device``: ``EndEffectorDevice``, the simulator as a device-node model, and its ``build(options)``.
"""
