"""The template for new hardware: copy this package, replace the loopback link with yours.

``link``: the ``HardwareLink`` interface (open / read / write / close, SI units) and ``LoopbackLink``;
``device``: ``TemplateDevice``, the DeviceModel over a link; ``cli``: ``python -m devices.adapters.template``.
See README.md in this folder for the steps.
"""

from devices.adapters.template.device import TemplateDevice
from devices.adapters.template.link import HardwareLink, LinkLimits, LoopbackLink, Reading, SetPoint

__all__ = ["HardwareLink", "LinkLimits", "LoopbackLink", "Reading", "SetPoint", "TemplateDevice"]
