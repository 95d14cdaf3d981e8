"""The bus contract: key expressions, typed messages, the codec and the recording columns.

Every process and tool imports from here; nothing spells a key or a message field by hand.
"""

from devices.protocol import keys
from devices.protocol.codec import DecodeError, DropCounter, decode, encode
from devices.protocol.messages import *  # noqa: F403
from devices.protocol.messages import PROTOCOL_VERSION

__all__ = ["keys", "encode", "decode", "DecodeError", "DropCounter", "PROTOCOL_VERSION"]
