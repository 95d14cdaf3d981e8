"""The device node: lifecycle + watchdog + bus publication around any device model.

- ``model``: the ``DeviceModel`` interface (``Actuation``, ``Measurement``, ``ModelDescription``);
- ``lifecycle``: the status transition table;
- ``node``: ``DeviceNode`` (transport-free; ``tick()`` / ``advance(n)``);
- ``clock``: ``RealTimeClock`` (sleep-to-deadline, lateness statistics);
- ``transport``: ``ZenohTransport`` (publishers, subscriber, queryables, liveliness);
- ``runner``: ``serve(node, session, stop)``;
- ``mock``: ``MockDevice`` (echoes commands, kind "mock").
"""

from devices.node.clock import ClockStats, RealTimeClock
from devices.node.lifecycle import transition
from devices.node.mock import MockDevice
from devices.node.model import Actuation, DeviceModel, Measurement, ModelDescription
from devices.node.node import DeviceNode

__all__ = ["DeviceNode", "DeviceModel", "Actuation", "Measurement", "ModelDescription", "MockDevice",
           "RealTimeClock", "ClockStats", "transition"]
