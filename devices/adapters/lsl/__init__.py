"""sEMG from Lab Streaming Layer amplifiers.

``blocks``: clock mapping and block assembly (pure); ``source``: ``LslEmgSource`` (pylsl inlet →
EmgBlocks on the device clock); ``cli``: ``python -m devices.adapters.lsl``, the EMG-amplifier device.
"""

from devices.adapters.lsl.blocks import BlockAssembler, ClockOffset
from devices.adapters.lsl.source import LslEmgSource, LslError, resolve

__all__ = ["BlockAssembler", "ClockOffset", "LslEmgSource", "LslError", "resolve"]
