"""Telemetry chunk format: about one second of a session's samples, columnar and compressed, and its envelope.

``data`` = zlib( t as float64 · n  ‖  every series as float32 · n, in ``columns`` order ). Time keeps
float64 so that a 30-minute session still resolves its 1–2 ms sample period; the signals are float32.

The **envelope** of a chunk (``telemetry_envelopes``, written with the chunk) is what a zoomed-out plot needs
of it without its samples: the chunk split into ``k`` sub-buckets of consecutive samples (``SUB_BUCKETS``,
~50 ms each in a 1 s chunk at 1 kHz; as many as samples in a shorter chunk) and, per sub-bucket, the time
of its first and last sample and, per series, its minimum and maximum (NaN ignored; NaN when the sub-bucket
has no value) and whether the minimum came first (the first occurrence of each; true when one sample is both).
Stored uncompressed (zlib saves about a tenth of the float extremes' bytes), little-endian; 5,851 bytes for
34 series and 20 sub-buckets, beside ~120 KB of chunk data::

    version u16 = 1 · k u16 · c u16 (series, in ``columns`` order)
    t_first f64[k] · t_last f64[k] · min f32[c][k] · max f32[c][k] · min_first bits[c·k] (numpy packbits)

Both sides (the recorder writing, ``backend.sessions.telemetry`` reading) find a bucket's extremes with
``first_extremes``, which is also what ``minmax_decimate`` uses.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from devices.protocol import TelemetryBatch

SUB_BUCKETS = 20  # 50 ms at 1 kHz: a one-minute zoom at 2,000 points (60 ms buckets) still reads envelopes
ENVELOPE_VERSION = 1


def pack_batches(batches: list[TelemetryBatch], columns: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Consecutive batches as (t float64 · n, block float32 · len(columns) × n); a series a batch lacks is NaN."""
    t = np.concatenate([np.asarray(b.t, dtype=np.float64) for b in batches])
    block = np.empty((len(columns), t.size), dtype=np.float32)
    for row, name in enumerate(columns):
        block[row] = np.concatenate([np.asarray(b.series.get(name, [np.nan] * len(b.t)), dtype=np.float32)
                                     for b in batches])
    return t, block


def encode_block(t: np.ndarray, block: np.ndarray) -> bytes:
    return zlib.compress(t.tobytes() + block.tobytes(), level=1)


def encode_chunk(batches: list[TelemetryBatch], columns: list[str]) -> tuple[bytes, np.ndarray]:
    """Pack consecutive batches into chunk bytes; returns (data, t)."""
    t, block = pack_batches(batches, columns)
    return encode_block(t, block), t


def decode_block(data: bytes, n_columns: int, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Chunk bytes back into (t, block) as ``pack_batches`` made them (read-only views of one buffer)."""
    raw = zlib.decompress(data)
    t = np.frombuffer(raw, dtype=np.float64, count=n_samples)
    block = np.frombuffer(raw, dtype=np.float32, offset=8 * n_samples).reshape(n_columns, n_samples)
    return t, block


def decode_chunk(data: bytes, columns: list[str], n_samples: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    t, block = decode_block(data, len(columns), n_samples)
    return t, {name: block[i] for i, name in enumerate(columns)}


# --- bucket extremes ------------------------------------------------------------------------------------


def first_min(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Per bucket of ``values`` (1-D; bucket i = values[starts[i]:starts[i + 1]], the last one to the end;
    ``starts`` strictly increasing from 0, so no bucket is empty): the index of its first minimum, NaN
    ignored; a bucket with no value but NaN gives its first index."""
    return _first_extreme(values, starts, np.fmin)


def first_max(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """As ``first_min``, for the first maximum."""
    return _first_extreme(values, starts, np.fmax)


def first_extremes(values: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(``first_min``, ``first_max``) of the same buckets."""
    return first_min(values, starts), first_max(values, starts)


def _first_extreme(values: np.ndarray, starts: np.ndarray, reduce: np.ufunc) -> np.ndarray:
    n = values.size
    ends = np.append(starts[1:], n)
    extreme = reduce.reduceat(values, starts)
    with np.errstate(invalid="ignore"):
        hits = np.flatnonzero(values == np.repeat(extreme, ends - starts))  # a NaN extreme matches nothing
    if hits.size == 0:
        return starts.copy()
    k = np.searchsorted(hits, starts)  # the first hit at or after each bucket's start…
    first = hits[np.minimum(k, hits.size - 1)]
    return np.where((k < hits.size) & (first < ends), first, starts)  # …if it is inside the bucket


def bucket_starts(n: int, buckets: int) -> np.ndarray:
    """The first index of each of ``buckets`` runs of consecutive samples out of ``n`` (sizes differ by ≤ 1)."""
    return np.linspace(0, n, buckets + 1).astype(np.int64)[:-1]


# --- envelopes ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Envelope:
    """A chunk's sub-buckets: ``t_first``/``t_last`` (k,); ``low``/``high``/``min_first`` (series, k)."""

    t_first: np.ndarray
    t_last: np.ndarray
    low: np.ndarray
    high: np.ndarray
    min_first: np.ndarray


def envelope_of(t: np.ndarray, block: np.ndarray, k: int = SUB_BUCKETS) -> Envelope:
    """The envelope of samples ``t`` (n,) and ``block`` (series × n, n ≥ 1)."""
    c, n = block.shape
    k = max(1, min(k, n))
    starts = bucket_starts(n, k)
    last = np.append(starts[1:], n) - 1
    # every series at once: the rows laid end to end, each row's buckets offset by its start
    flat_starts = (np.arange(c)[:, None] * n + starts[None, :]).ravel()
    i_min, i_max = first_extremes(np.ascontiguousarray(block).ravel(), flat_starts)
    flat = block.ravel()
    shape = (c, k)
    return Envelope(t_first=np.asarray(t[starts], np.float64), t_last=np.asarray(t[last], np.float64),
                    low=flat[i_min].reshape(shape).astype(np.float32),
                    high=flat[i_max].reshape(shape).astype(np.float32), min_first=(i_min <= i_max).reshape(shape))


@lru_cache(maxsize=64)
def _envelope_dtype(k: int, c: int) -> np.dtype:
    return np.dtype([("version", "<u2"), ("k", "<u2"), ("c", "<u2"), ("t_first", "<f8", (k,)), ("t_last", "<f8", (k,)),
                     ("low", "<f4", (c, k)), ("high", "<f4", (c, k)), ("order", "u1", ((c * k + 7) // 8,))])


def encode_envelope(envelope: Envelope) -> bytes:
    c, k = envelope.low.shape
    record = np.zeros((), _envelope_dtype(k, c))
    record["version"], record["k"], record["c"] = ENVELOPE_VERSION, k, c
    record["t_first"], record["t_last"] = envelope.t_first, envelope.t_last
    record["low"], record["high"] = envelope.low, envelope.high
    record["order"] = np.packbits(envelope.min_first.ravel())
    return record.tobytes()


def decode_envelope(blob: bytes) -> Envelope:
    return decode_envelopes([blob])


def decode_envelopes(blobs: list[bytes]) -> Envelope:
    """Envelopes of the same layout (the same ``k`` and series), laid end to end as one of all their
    sub-buckets: ``t_first``/``t_last`` (m·k,), ``low``/``high``/``min_first`` (series, m·k)."""
    version, k, c = (int(v) for v in np.frombuffer(blobs[0], "<u2", count=3))
    if version != ENVELOPE_VERSION:
        raise ValueError(f"telemetry envelope version {version}: this backend reads version {ENVELOPE_VERSION}")
    dtype = _envelope_dtype(k, c)
    if any(len(blob) != dtype.itemsize for blob in blobs):
        raise ValueError("telemetry envelopes of different layouts decoded together")
    records = np.frombuffer(b"".join(blobs), dtype)
    if np.any(records["version"] != version) or np.any(records["k"] != k) or np.any(records["c"] != c):
        raise ValueError("telemetry envelopes of different layouts decoded together")
    m = records.size

    def by_series(field: np.ndarray) -> np.ndarray:  # (m, c, k) -> (c, m·k)
        return field.transpose(1, 0, 2).reshape(c, m * k)

    bits = np.unpackbits(records["order"], axis=1, count=c * k).astype(bool).reshape(m, c, k)
    return Envelope(t_first=records["t_first"].reshape(m * k), t_last=records["t_last"].reshape(m * k),
                    low=by_series(records["low"]), high=by_series(records["high"]), min_first=by_series(bits))
