"""``WithEmg(model, source)``: any device model with its sEMG taken from a live source (e.g. LSL).

The source gives ``channels`` (names), ``rate_hz`` (Hz), ``extra`` (facts for the DeviceInfo) and
``read(block, now) -> [(t0 s, samples (channels, block) mV)]``, where ``now`` is the device time at which
the current control period started. The node calls ``read_emg`` last in every period, so that time is
the device time at the previous call; the wrapper counts it from the ``dt`` of every physics tick.
Everything else (describe, step, measure, reference, on_activate, configure, the E-stop input) is the
wrapped model's.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from devices.node.model import Actuation, DeviceModel, Measurement, ModelDescription


class WithEmg(DeviceModel):
    def __init__(self, model: DeviceModel, source):
        self.model = model
        self.source = source
        self._t = 0.0  # device time, s
        self._period_start = 0.0

    def describe(self) -> ModelDescription:
        d = self.model.describe()
        return dataclasses.replace(d, emg_channels=list(self.source.channels), emg_rate_hz=self.source.rate_hz,
                                   extra={**d.extra, **self.source.extra})

    def step(self, actuation: Actuation, dt: float) -> None:
        self.model.step(actuation, dt)
        self._t += dt

    def measure(self) -> Measurement:
        return self.model.measure()

    def reference(self):
        return self.model.reference()

    def on_activate(self) -> None:
        self.model.on_activate()

    def configure(self, config: dict) -> None:
        self.model.configure(config)

    @property
    def estop_input(self) -> bool:  # the node reads the button of the wrapped device
        return self.model.estop_input

    @estop_input.setter
    def estop_input(self, pressed: bool) -> None:
        self.model.estop_input = pressed

    def read_emg(self, block: int) -> list[tuple[float, np.ndarray]]:
        now, self._period_start = self._period_start, self._t
        return self.source.read(block, now)
