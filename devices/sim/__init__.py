"""Device simulators: ``pvsed`` (1-DOF elbow exoskeleton with VSA + virtual patient). Run one on the bus
with ``python -m devices.sim`` (see ``devices.sim.cli``)."""
