"""Reading recorded telemetry back: chunks → arrays, time window, min/max decimation that keeps peaks (from
the samples, or from the chunks' envelopes when the plot is zoomed out)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator

import numpy as np
from sqlalchemy import Text, cast, select
from sqlalchemy.orm import Session

from backend.db.models import TelemetryChunk, TelemetryEnvelope
from backend.recorder.chunks import (
    SUB_BUCKETS,
    Envelope,
    bucket_starts,
    decode_block,
    decode_chunk,
    decode_envelopes,
    envelope_of,
    first_extremes,
    first_max,
    first_min,
)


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


def load_decimated(db: Session, session_id: int, start: float | None = None, end: float | None = None,
                   max_points: int = 5000) -> tuple[np.ndarray, dict[str, np.ndarray], bool]:
    """The samples of [start, end] reduced to at most ``max_points`` (what the review plot asks for):
    ``(t, series, decimated)``, as ``minmax_decimate`` of ``load`` returns them, without reading every sample.

    The window is cut into ``max_points // 2`` buckets of equal duration. When a bucket is at least as long
    as the chunks' envelope sub-buckets (~50 ms), only the envelopes are read (``telemetry_envelopes``, never
    the chunks' data): each sub-bucket goes to the bucket its first sample falls in, and each bucket becomes
    two points at the time of its first and last sample holding, per series, its minimum and maximum in the
    order they occurred; buckets with no sub-bucket are left out. The chunks the window's ends cut, and
    chunks recorded without an envelope, have their envelope computed from their samples (only those inside
    the window). A shorter window, or one with at most ``max_points`` samples, is read sample by sample and
    ``minmax_decimate``d.
    """
    if max_points < 2:
        return minmax_decimate(*load(db, session_id, start, end), max_points)
    query = (select(TelemetryChunk.id, TelemetryChunk.t0, TelemetryChunk.t1, TelemetryChunk.n_samples,
                    cast(TelemetryChunk.columns, Text).label("columns"), TelemetryEnvelope.data)
             .outerjoin(TelemetryEnvelope, TelemetryEnvelope.chunk_id == TelemetryChunk.id)
             .where(TelemetryChunk.session_id == session_id).order_by(TelemetryChunk.seq))
    if start is not None:
        query = query.where(TelemetryChunk.t1 >= start)
    if end is not None:
        query = query.where(TelemetryChunk.t0 <= end)
    rows = db.execute(query).all()
    if not rows:
        return np.empty(0), {}, False
    t0 = np.array([row.t0 for row in rows])
    t1 = np.array([row.t1 for row in rows])
    n = np.array([row.n_samples for row in rows])
    low = t0[0] if start is None else max(start, t0[0])
    high = t1[-1] if end is None else min(end, t1[-1])
    buckets = max_points // 2
    width = (high - low) / buckets
    stored = [row.data is not None for row in rows]
    k = np.array([int.from_bytes(row.data[2:4], "little") if has else min(SUB_BUCKETS, row.n_samples)
                  for row, has in zip(rows, stored)])
    if (not math.isfinite(width) or width <= 0 or _samples_in(t0, t1, n, low, high) <= max_points
            or width < _sub_bucket_s(t0, t1, n, k)):
        return minmax_decimate(*load(db, session_id, start, end), max_points)

    parsed: dict[str, list[str]] = {}  # the chunks of a session mostly share one list of columns: parsed once
    columns = []
    for row in rows:
        listed = parsed.get(row.columns)
        if listed is None:
            listed = parsed[row.columns] = json.loads(row.columns)
        columns.append(listed)
    names = list(dict.fromkeys(name for listed in parsed.values() for name in listed))
    # runs of consecutive chunks whose stored envelopes share a layout decode at once; the others (cut by
    # the window, or recorded without an envelope) are computed from their samples
    parts: list[tuple[list[str], list[bytes] | int]] = []
    whole = (t0 >= low) & (t1 <= high)
    for i, row in enumerate(rows):
        if stored[i] and whole[i]:
            previous = parts[-1] if parts else None
            if (previous is not None and isinstance(previous[1], list) and previous[0] is columns[i]
                    and len(previous[1][0]) == len(row.data)):
                previous[1].append(row.data)
            else:
                parts.append((columns[i], [row.data]))
        else:
            parts.append((columns[i], row.id))
    computed = _envelopes_from_samples(db, [part for _, part in parts if isinstance(part, int)], low, high)
    envelopes = [(listed, decode_envelopes(part) if isinstance(part, list) else computed[part])
                 for listed, part in parts]
    envelopes = [(listed, envelope) for listed, envelope in envelopes if envelope is not None]
    if not envelopes:
        return np.empty(0), {name: np.empty(0, np.float32) for name in names}, False
    return _combine(envelopes, names, low, width, buckets)


def _envelopes_from_samples(db: Session, chunk_ids: list[int], low: float,
                            high: float) -> dict[int, Envelope | None]:
    """The envelopes of these chunks' samples in [low, high] (None for a chunk with none there)."""
    out: dict[int, Envelope | None] = {}
    for i in range(0, len(chunk_ids), 500):
        query = select(TelemetryChunk.id, TelemetryChunk.data, TelemetryChunk.columns, TelemetryChunk.n_samples)
        for chunk in db.execute(query.where(TelemetryChunk.id.in_(chunk_ids[i:i + 500]))):
            t, block = decode_block(chunk.data, len(chunk.columns), chunk.n_samples)
            if t[0] >= low and t[-1] <= high:  # a chunk recorded without an envelope, whole in the window
                out[chunk.id] = envelope_of(t, block)
                continue
            inside = (t >= low) & (t <= high)
            out[chunk.id] = envelope_of(t[inside], block[:, inside]) if inside.any() else None
    return out


def _samples_in(t0: np.ndarray, t1: np.ndarray, n: np.ndarray, low: float, high: float) -> float:
    """About how many samples the chunks hold in [low, high] (the cut chunks prorated by time)."""
    span = t1 - t0
    inside = np.minimum(t1, high) - np.maximum(t0, low)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(span > 0, np.clip(inside / span, 0.0, 1.0), 1.0)
    return float(np.sum(n * share))


def _sub_bucket_s(t0: np.ndarray, t1: np.ndarray, n: np.ndarray, k: np.ndarray) -> float:
    """The chunks' typical envelope sub-bucket duration, s: the median over chunks of a chunk's duration (one
    sample period included) over its number of sub-buckets."""
    with np.errstate(divide="ignore", invalid="ignore"):
        spans = np.where(n > 1, (t1 - t0) * n / np.maximum(n - 1, 1) / np.maximum(k, 1), 0.0)
    return float(np.median(spans))


def _combine(parts: list[tuple[list[str], Envelope]], names: list[str], low: float, width: float,
             buckets: int) -> tuple[np.ndarray, dict[str, np.ndarray], bool]:
    """Chunks' envelopes (in time order) merged into buckets of ``width`` s from ``low``."""
    c = len(names)
    if all(columns == names for columns, _ in parts):
        envelopes = [envelope for _, envelope in parts]
    else:  # a series a chunk lacks is NaN there, as ``load`` has it
        row_of = {name: i for i, name in enumerate(names)}
        envelopes = []
        for columns, envelope in parts:
            rows = [row_of[name] for name in columns]
            k = envelope.t_first.size
            low_, high_ = np.full((c, k), np.nan, np.float32), np.full((c, k), np.nan, np.float32)
            first = np.ones((c, k), bool)
            low_[rows], high_[rows], first[rows] = envelope.low, envelope.high, envelope.min_first
            envelopes.append(Envelope(envelope.t_first, envelope.t_last, low_, high_, first))
    t_first = np.concatenate([e.t_first for e in envelopes])
    t_last = np.concatenate([e.t_last for e in envelopes])
    lows = np.concatenate([e.low for e in envelopes], axis=1)
    highs = np.concatenate([e.high for e in envelopes], axis=1)
    min_first = np.concatenate([e.min_first for e in envelopes], axis=1)
    if np.any(np.diff(t_first) < 0):  # chunks are in seq order, which is time order; in case it is not
        order = np.argsort(t_first, kind="stable")
        t_first, t_last, lows, highs, min_first = (t_first[order], t_last[order], lows[:, order],
                                                   highs[:, order], min_first[:, order])
    s = t_first.size
    bucket = np.clip(np.floor((t_first - low) / width), 0, buckets - 1).astype(np.int64)
    starts = np.flatnonzero(np.r_[True, bucket[1:] != bucket[:-1]])
    last = np.append(starts[1:], s) - 1
    # every series at once: the rows laid end to end, each row's buckets offset by its start
    flat_starts = (np.arange(c)[:, None] * s + starts[None, :]).ravel()
    i_min, i_max = first_min(lows.ravel(), flat_starts), first_max(highs.ravel(), flat_starts)
    v_min, v_max = lows.ravel()[i_min], highs.ravel()[i_max]
    # the minimum first: from an earlier sub-bucket, or from the same one where it came first
    first = (i_min < i_max) | ((i_min == i_max) & min_first.ravel()[i_min])
    g = starts.size
    pairs = np.empty((c, 2 * g), np.float32)
    pairs[:, 0::2] = np.where(first, v_min, v_max).reshape(c, g)
    pairs[:, 1::2] = np.where(first, v_max, v_min).reshape(c, g)
    t_out = np.empty(2 * g)
    t_out[0::2], t_out[1::2] = t_first[starts], t_last[last]
    return t_out, {name: pairs[i] for i, name in enumerate(names)}, True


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
