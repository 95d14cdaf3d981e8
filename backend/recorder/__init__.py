"""Telemetry recording: chunk format and the recorder thread."""
