"""Therapy sessions: start/stop through the runtime, recorded telemetry and events, live stream."""
