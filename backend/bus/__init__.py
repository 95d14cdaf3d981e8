"""The backend's side of the Zenoh bus: device presence, runtime control queries, telemetry and events."""

from backend.bus.bridge import BusBridge, DeviceEntry, RuntimeUnavailable

__all__ = ["BusBridge", "DeviceEntry", "RuntimeUnavailable"]
