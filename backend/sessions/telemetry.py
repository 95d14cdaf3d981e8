"""Reading recorded telemetry back: chunks → arrays, time window, min/max decimation that keeps peaks."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.db.models import TelemetryChunk
from backend.recorder.chunks import bucket_starts, decode_chunk, first_extremes


def load(db: Session, session_id: int, start: float | None = None,
         end: float | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """All samples of a session in [start, end] (device time, s), in sample order."""
    query = select(TelemetryChunk).where(TelemetryChunk.session_id == session_id).order_by(TelemetryChunk.seq)
    if start is not None:
        query = query.where(TelemetryChunk.t1 >= start)
    if end is not None:
        query = query.where(TelemetryChunk.t0 <= end)
    decoded = [decode_chunk(chunk.data, chunk.columns, chunk.n_samples) for chunk in db.scalars(query)]
    if not decoded:
        return np.empty(0), {}
    names = list(dict.fromkeys(name for _, series in decoded for name in series))
    t = np.concatenate([chunk_t for chunk_t, _ in decoded])
    data = {name: np.concatenate([series.get(name, np.full(chunk_t.size, np.nan, np.float32))
                                  for chunk_t, series in decoded]) for name in names}
    mask = np.ones(t.size, bool)
    if start is not None:
        mask &= t >= start
    if end is not None:
        mask &= t <= end
    return t[mask], {name: values[mask] for name, values in data.items()}


def iter_chunks(db: Session, session_id: int) -> Iterator[tuple[np.ndarray, dict[str, np.ndarray]]]:
    """A session's samples chunk by chunk, in order (for streaming: one ~1 s chunk in memory at a time)."""
    query = select(TelemetryChunk).where(TelemetryChunk.session_id == session_id).order_by(TelemetryChunk.seq)
    for chunk in db.scalars(query):
        yield decode_chunk(chunk.data, chunk.columns, chunk.n_samples)


def minmax_decimate(t: np.ndarray, series: dict[str, np.ndarray],
                    max_points: int) -> tuple[np.ndarray, dict[str, np.ndarray], bool]:
    """Reduce to at most ``max_points`` samples, keeping each bucket's minimum and maximum of every series.

    Each bucket of consecutive samples (``max_points // 2`` of them, sizes differing by at most one) becomes
    two points, at the bucket's first and last time; per series they hold its minimum and maximum (NaN
    ignored; the first occurrence of each) in the order they occurred, so peaks survive any zoom level.
    """
    n = t.size
    if n <= max_points or max_points < 2:
        return t, series, False
    buckets = max_points // 2
    starts = bucket_starts(n, buckets)
    last = np.append(starts[1:], n) - 1
    t_out = np.empty(2 * buckets)
    t_out[0::2], t_out[1::2] = t[starts], t[last]
    out: dict[str, np.ndarray] = {}
    for name, values in series.items():
        i_min, i_max = first_extremes(values, starts)
        pair = np.empty(2 * buckets, dtype=values.dtype)
        pair[0::2], pair[1::2] = values[np.minimum(i_min, i_max)], values[np.maximum(i_min, i_max)]
        out[name] = pair
    return t_out, out, True


def decimate_to_rate(t: list[float], series: dict[str, list[float]],
                     max_rate_hz: float) -> tuple[list[float], dict[str, list[float | None]]]:
    """One live batch reduced to at most ``max_rate_hz`` samples per second (min/max pairs, as
    ``minmax_decimate``; at least the pair of one bucket). A batch already slower is returned as it came."""
    n = len(t)
    if n < 3:
        return as_json_lists(np.asarray(t, float), {k: np.asarray(v, float) for k, v in series.items()})
    duration = (t[-1] - t[0]) * n / (n - 1)  # the batch's n sample periods
    max_points = max(2, 2 * math.floor(max_rate_hz * duration / 2))
    times = np.asarray(t, float)
    arrays = {name: np.asarray(values, float) for name, values in series.items()}
    times, arrays, _ = minmax_decimate(times, arrays, max_points)
    return as_json_lists(times, arrays)


def as_json_lists(t: np.ndarray, series: dict[str, np.ndarray]) -> tuple[list[float], dict[str, list[float | None]]]:
    def clean(values: np.ndarray) -> list[float | None]:
        return [None if not math.isfinite(v) else v for v in values.astype(float).tolist()]

    return t.astype(float).tolist(), {name: clean(values) for name, values in series.items()}
