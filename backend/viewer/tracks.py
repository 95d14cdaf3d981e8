"""The samples the 3D view draws from: a live session's recent track, or an ended session's recording.

- ``LiveTrack``: the newest sample, for the arm, and the last sample of a telemetry batch at most
  ``LIVE_HZ`` times a second over the last ``LIVE_KEEP_S`` seconds, for the trails of the hand and of the
  reference.
- ``Recording``: an ended session read back from the recorder's chunks and thinned to ``REPLAY_HZ`` by
  keeping one whole sample per 1/REPLAY_HZ of device time, and the last sample (the replay ends where the
  session ended). Not min/max decimation: that keeps each
  column's extremes from different instants, and a replayed arm must show postures that happened.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Mapping

import numpy as np
from sqlalchemy.orm import Session

from backend.sessions import telemetry

LIVE_KEEP_S = 12.0
LIVE_HZ = 25.0  # points kept per second for the trails
REPLAY_HZ = 25.0
TRAIL_COLUMNS = ("x", "y", "x_ref", "y_ref", "q_0", "q_1", "q_ref_0", "q_ref_1")


class LiveTrack:
    """One live session's newest sample and its recent track (thread-safe: the bus thread appends)."""

    def __init__(self, keep_s: float = LIVE_KEEP_S):
        self.keep_s = keep_s
        self.latest: dict[str, float] = {}
        self._points: deque[tuple[float, dict[str, float]]] = deque()
        self._lock = threading.Lock()

    def append(self, t: list[float], series: Mapping[str, list[float]]) -> None:
        if not t:
            return
        last = {name: float(values[-1]) for name, values in series.items() if values}
        with self._lock:
            if self._points and t[-1] < self._points[-1][0]:
                self._points.clear()  # the device clock restarted
            self.latest = last
            if self._points and t[-1] - self._points[-1][0] < 1.0 / LIVE_HZ - 1e-9:
                return
            self._points.append((float(t[-1]), {k: last[k] for k in TRAIL_COLUMNS if k in last}))
            while self._points and self._points[0][0] < t[-1] - self.keep_s:
                self._points.popleft()

    @property
    def last_t(self) -> float:
        with self._lock:
            return self._points[-1][0] if self._points else -math.inf

    def window(self, seconds: float) -> dict[str, np.ndarray]:
        """The track's columns over its last ``seconds`` (oldest first)."""
        with self._lock:
            if not self._points:
                return {}
            t_end = self._points[-1][0]
            points = [p for t, p in self._points if t >= t_end - seconds]
        names = {name for p in points for name in p}
        return {name: np.array([p.get(name, math.nan) for p in points]) for name in names}


class Recording:
    """An ended session's samples at ``REPLAY_HZ``; times relative to its first sample (s)."""

    def __init__(self, t: np.ndarray, series: dict[str, np.ndarray]):
        self.t0 = float(t[0]) if t.size else 0.0
        self.t = np.asarray(t, float) - self.t0
        self.series = series

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if self.t.size else 0.0

    def __len__(self) -> int:
        return int(self.t.size)

    def index_at(self, t: float) -> int:
        """The last sample at or before ``t`` (s from the start), clamped to the recording."""
        if not self.t.size:
            raise IndexError("the recording is empty")
        return int(min(max(np.searchsorted(self.t, t, side="right") - 1, 0), self.t.size - 1))

    def sample(self, i: int) -> dict[str, float]:
        return {name: float(values[i]) for name, values in self.series.items()}

    def window(self, i: int, seconds: float) -> dict[str, np.ndarray]:
        """Every column over the ``seconds`` up to sample ``i`` (included)."""
        start = int(np.searchsorted(self.t, self.t[i] - seconds, side="left"))
        return {name: values[start:i + 1] for name, values in self.series.items()}


def thin(t: np.ndarray, rate_hz: float, previous_bucket: float = -math.inf) -> np.ndarray:
    """Indices of the first sample in each 1/rate_hz bucket of device time, after ``previous_bucket``."""
    buckets = np.floor(np.asarray(t, float) * rate_hz)
    keep = np.empty(buckets.size, bool)
    if buckets.size:
        keep[0] = buckets[0] != previous_bucket
        keep[1:] = buckets[1:] != buckets[:-1]
    return np.flatnonzero(keep)


def load_recording(db: Session, session_id: int, rate_hz: float = REPLAY_HZ) -> Recording:
    """A session's recorded telemetry, chunk by chunk (one ~1 s chunk decoded at a time), thinned."""
    times: list[np.ndarray] = []
    columns: dict[str, list[np.ndarray]] = {}
    kept = 0
    previous = -math.inf
    last: tuple[np.ndarray, dict[str, np.ndarray]] | None = None  # the final sample, kept for the replay's end
    for chunk_t, chunk_series in telemetry.iter_chunks(db, session_id):
        if not chunk_t.size:
            continue
        keep = thin(chunk_t, rate_hz, previous)
        last = (chunk_t[-1:], {name: values[-1:] for name, values in chunk_series.items()})
        previous = math.floor(float(chunk_t[-1]) * rate_hz)
        for name in chunk_series.keys() - columns.keys():
            columns[name] = [np.full(kept, np.nan, np.float32)]
        for name, parts in columns.items():
            values = chunk_series.get(name)
            parts.append(values[keep] if values is not None else np.full(keep.size, np.nan, np.float32))
        times.append(chunk_t[keep])
        kept += keep.size
    last_kept = next((float(ts[-1]) for ts in reversed(times) if ts.size), -math.inf)
    if last is not None and float(last[0][0]) > last_kept:
        for name, parts in columns.items():
            parts.append(last[1].get(name, np.full(1, np.nan, np.float32)))
        times.append(last[0])
    t = np.concatenate(times) if times else np.empty(0)
    return Recording(t, {name: np.concatenate(parts) for name, parts in columns.items()})  # float32, as stored
