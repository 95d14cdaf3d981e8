"""Device simulators, each a device model plus a virtual patient: ``pvsed`` (1-DOF elbow exoskeleton with
a variable stiffness actuator), ``end_effector`` (2-DOF planar pneumatic end-effector robot), ``cable_arm``
(2-DOF cable-driven shoulder–elbow arm); ``patient`` holds what their virtual patients share. Run one on
the bus with ``python -m devices.sim KIND --id ID`` (``devices.sim.cli``; kinds in ``devices.sim.kinds``).
See docs/simulators.md."""
