"""Command timing as the device sees it: is the command answering state k applied at tick k+1, and how
long after state k was published did it arrive?

One clock (``time.perf_counter`` in the device process), so no clock offset between processes enters the
figures. The node calls ``published(k)`` just before it sends state k, ``arrived(state_seq, now)`` when a
command comes in (``now`` taken on entry of ``DeviceNode.on_command``, before decoding), and ``judge(applied)``
at the command intake of tick k+1 with the command it applies there (None: nothing new). A tick is on time
when the applied command answers state k, late otherwise (nothing arrived in time, or only an older one).

Only active periods count, from the first command applied after each activation (the start-up handshake
of a session is not part of the loop's timing). Latency is the *round trip* state → runtime → command,
through whatever routes between them; the first command answering each state gives one sample.

Everything is preallocated (Python lists: the node touches one element at a time, where numpy's scalar
indexing costs more than the bookkeeping itself): publication times of the last ``window`` states, the last ``ring`` latency
samples. ``arrived`` runs in a bus thread and ``published`` / ``judge`` in the tick thread; each field is
written by one of them only.
"""

from __future__ import annotations

import time

import numpy as np


class CommandTiming:
    def __init__(self, ring: int = 1 << 17, window: int = 1 << 12, clock=time.perf_counter):
        self._clock = clock
        self._window = window
        self._published_t = [0.0] * window
        self._published_seq = [-1] * window
        self._ring = [0.0] * ring
        self.armed = False  # set by the node at the first command applied after an activation
        self.last_published = -2  # seq of the last state stamped (-2: none, never the seq before a state)
        self.stamped = 0  # states published while counting
        # written by the bus thread
        self.samples = 0
        self.latency_max_s = 0.0
        self._answered = -1
        # written by the tick thread
        self.on_time = 0
        self.late = 0
        self._run = 0
        self.longest_late_run = 0

    def published(self, seq: int) -> None:
        i = seq % self._window
        self._published_t[i] = self._clock()
        self._published_seq[i] = seq  # after the time: a reader that sees the seq sees its time
        self.last_published = seq
        self.stamped += 1

    def arrived(self, state_seq: int, now: float) -> None:
        if state_seq <= self._answered:
            return  # not the first command answering that state (or an out-of-band stop, state_seq -1)
        i = state_seq % self._window
        if self._published_seq[i] != state_seq:
            return  # a state published before counting began (or too long ago)
        self._answered = state_seq
        latency = now - self._published_t[i]
        self._ring[self.samples % len(self._ring)] = latency
        self.samples += 1
        if latency > self.latency_max_s:
            self.latency_max_s = latency

    def judge(self, applied_state_seq: int | None, previous_seq: int) -> None:
        if applied_state_seq is not None and applied_state_seq == previous_seq:
            self.on_time += 1
            self._run = 0
        else:
            self.late += 1
            self._run += 1
            if self._run > self.longest_late_run:
                self.longest_late_run = self._run

    def summary(self) -> dict:
        judged = self.on_time + self.late
        n = min(self.samples, len(self._ring))
        recent = np.asarray(self._ring[:n]) if n else np.zeros(1)
        return {"ticks_judged": judged, "on_time": self.on_time, "late": self.late,
                "on_time_ratio": self.on_time / judged if judged else 0.0,
                "longest_late_run": self.longest_late_run, "states_stamped": self.stamped,
                "latency_samples": self.samples, "unanswered": max(0, self.stamped - self.samples),
                "latency_p50_ms": float(np.percentile(recent, 50)) * 1e3,
                "latency_p99_ms": float(np.percentile(recent, 99)) * 1e3,
                "latency_max_ms": self.latency_max_s * 1e3}
