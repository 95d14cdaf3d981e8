"""Garbage-collection pauses of a process, measured through ``gc.callbacks``.

A collection stops every Python thread of the process (it holds the GIL), so a pause in a bus thread delays
the control loop as much as one in the loop's own thread. ``GcPauses.start()`` hooks the collector (device
nodes and the control runtime call it once their start-up heap is frozen, so the explicit start-up
collection is not counted); ``summary()`` gives count, total and longest pause and the count per generation.
The callback keeps a few numbers only: nothing grows while the loop runs.
"""

from __future__ import annotations

import gc
import time


class GcPauses:
    def __init__(self, clock=time.perf_counter):
        self._clock = clock
        self._t0 = -1.0
        self._hook = self._on_gc  # one bound method, so that stop() removes the very object start() added
        self.count = 0
        self.total_s = 0.0
        self.max_s = 0.0
        self.over_1ms = 0
        self.by_generation = [0, 0, 0]

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = self._clock()
            return
        if self._t0 < 0:  # started in the middle of a collection
            return
        pause = self._clock() - self._t0
        self._t0 = -1.0
        self.count += 1
        self.total_s += pause
        if pause > self.max_s:
            self.max_s = pause
        if pause > 1e-3:
            self.over_1ms += 1
        generation = info.get("generation", 0)
        if 0 <= generation < 3:
            self.by_generation[generation] += 1

    def start(self) -> "GcPauses":
        if self._hook not in gc.callbacks:
            gc.callbacks.append(self._hook)
        return self

    def stop(self) -> None:
        if self._hook in gc.callbacks:
            gc.callbacks.remove(self._hook)

    def summary(self) -> dict:
        return {"count": self.count, "total_ms": self.total_s * 1e3, "max_ms": self.max_s * 1e3,
                "over_1ms": self.over_1ms, "by_generation": list(self.by_generation),
                "frozen_objects": gc.get_freeze_count()}
