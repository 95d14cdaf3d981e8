"""The MVC calibration trial, free of I/O: raw sEMG blocks in, live envelopes and per-channel MVC out.

While the patient contracts as hard as they can for ``duration_s`` (device time, counted in sEMG
samples), the envelope of each channel is streamed as telemetry (columns ``mvc_envelope_<channel>``, mV, ~50 Hz) so
the clinician sees the effort. At the end the MVC of each channel is computed from the whole raw trial by
``controllers.emg.mvc_from_trial`` with the conditioning the sessions use (the bindings' default envelope),
so a value calibrated here normalises exactly the envelope a session computes.
"""

from __future__ import annotations

import math
import time

import numpy as np

from controllers.emg import EnvelopeFilter, mvc_from_trial
from devices.protocol import DeviceInfo, EmgBlock, SessionEvent, TelemetryBatch
from devices.protocol.columns import calibration_columns

TELEMETRY_RATE_HZ = 50.0


class MvcCalibration:
    def __init__(self, calibration_id: str, info: DeviceInfo, duration_s: float):
        if not info.emg_channels:
            raise ValueError(f"device {info.device_id} has no sEMG channels to calibrate")
        self.calibration_id = calibration_id
        self.info = info
        self.fs = float(info.emg_rate_hz)
        self.samples_needed = int(round(duration_s * self.fs))
        self.columns = [column.name for column in calibration_columns(info.emg_channels)]
        self._filter = EnvelopeFilter(self.fs)
        self._blocks: list[np.ndarray] = []
        self._samples = 0
        self._every = max(1, int(round(self.fs / TELEMETRY_RATE_HZ)))
        self._batch_seq = 0
        self._event_seq = 0
        self.last_t = math.nan
        self.mvc: list[float] = []

    @property
    def done(self) -> bool:
        return self._samples >= self.samples_needed

    @property
    def progress(self) -> float:
        return min(1.0, self._samples / self.samples_needed)

    def on_emg(self, block: EmgBlock) -> TelemetryBatch | None:
        """Take one raw block (channels × n, mV); return the live-envelope batch of its samples."""
        if self.done or not block.samples or not block.samples[0]:
            return None
        raw = np.asarray(block.samples, dtype=float)[:, : self.samples_needed - self._samples]
        self._blocks.append(raw)
        envelope = self._filter.step(raw)
        first = self._samples
        self._samples += raw.shape[1]
        self.last_t = block.t0 + (raw.shape[1] - 1) / self.fs
        # one row per telemetry period: the envelope at the samples whose index is a multiple of _every
        picks = [i for i in range(raw.shape[1]) if (first + i) % self._every == 0]
        if not picks:
            return None
        batch = TelemetryBatch(session_id=self.calibration_id, seq=self._batch_seq,
                               t=[block.t0 + i / self.fs for i in picks],
                               series={col: [float(envelope[c, i]) for i in picks]
                                       for c, col in enumerate(self.columns)})
        self._batch_seq += 1
        return batch

    def result(self) -> list[float]:
        """Per-channel MVC (mV) from the whole trial; raises ValueError when a channel shows no activity."""
        raw = np.concatenate(self._blocks, axis=1)
        self.mvc = [float(v) for v in mvc_from_trial(raw, self.fs)]
        return self.mvc

    def event(self, kind: str, message: str, data: dict | None = None) -> SessionEvent:
        event = SessionEvent(session_id=self.calibration_id, seq=self._event_seq, t=self.last_t,
                             wall_time=time.time(), kind=kind, message=message, data=data or {})
        self._event_seq += 1
        return event
