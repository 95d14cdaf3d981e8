"""What every check gets: the probe on the bus, the run's configuration and what earlier checks learnt."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from devices.protocol.messages import DeviceInfo
from devices.conformance.probe import Probe


@dataclass(frozen=True)
class Config:
    wait_s: float = 10.0  # how long the device may take to show up on the bus (liveliness, info), s
    stream_s: float = 2.0  # recording window of the state / reference / EMG streams, s
    command_s: float = 0.6  # how long the watchdog check commands every state before it goes silent, s
    follow_s: float = 0.3  # how long the lifecycle check commands every state, s
    reply_timeout_s: float = 2.0  # query replies (info, device_control), s
    status_timeout_s: float = 1.0  # how long a status change may take to show in the state stream, s
    transport_allowance_s: float = 0.010  # bus + scheduling latency allowed on top of a device deadline, s
    # Joint angles may read slightly beyond joint_min/joint_max: end stops are compliant and sensors noisy
    # (the runtime's supervisor allows 5°). Beyond this much (rad) the stream check fails; any excursion
    # is reported. Velocities get no tolerance: the node itself trips on over-speed.
    joint_limit_tol: float = math.radians(1.0)
    check_timeout_s: float = 15.0  # a check still running after this long fails (the stream check adds stream_s)


@dataclass
class Context:
    probe: Probe
    config: Config = field(default_factory=Config)
    info: DeviceInfo | None = None
    recording: dict[str, Any] | None = None  # the stream window, recorded once for the three stream checks
    appear_by: float | None = None  # time.monotonic() by which the device must have shown up (wait_s from the start)

    def appear_deadline(self) -> float:
        """The one deadline for the device to show up, shared by the liveliness and info checks."""
        if self.appear_by is None:
            self.appear_by = time.monotonic() + self.config.wait_s
        return self.appear_by

    @property
    def device_id(self) -> str:
        return self.probe.device_id

    @property
    def period(self) -> float:
        """Control period, s (needs the info)."""
        assert self.info is not None
        return 1.0 / self.info.rate_hz

    def periods(self, seconds: float) -> int:
        """How many control periods ``seconds`` s hold (at least 1)."""
        return max(1, int(round(seconds / self.period)))
