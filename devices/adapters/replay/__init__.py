"""Replay: a recorded session (CSV) and/or raw sEMG (.npy) published as a live device.

``files``: the formats and their checks; ``track``: sampling a recording at any time; ``model``: the
``ReplayModel`` the DeviceNode runs; ``cli``: ``python -m devices.adapters.replay``.
"""

from devices.adapters.replay.files import EmgRecording, Recording, RecordingError, load_csv, load_npy
from devices.adapters.replay.model import ReplayModel, follow_playback

__all__ = ["Recording", "EmgRecording", "RecordingError", "load_csv", "load_npy", "ReplayModel", "follow_playback"]
