"""Telemetry chunk format: about one second of a session's samples, columnar and compressed.

``data`` = zlib( t as float64 · n  ‖  every series as float32 · n, in ``columns`` order ). Time keeps
float64 so that a 30-minute session still resolves its 1–2 ms sample period; the signals are float32.
"""

from __future__ import annotations

import zlib

import numpy as np

from devices.protocol import TelemetryBatch


def encode_chunk(batches: list[TelemetryBatch], columns: list[str]) -> tuple[bytes, np.ndarray]:
    """Pack consecutive batches into chunk bytes; returns (data, t)."""
    t = np.concatenate([np.asarray(b.t, dtype=np.float64) for b in batches])
    block = np.empty((len(columns), t.size), dtype=np.float32)
    for row, name in enumerate(columns):
        block[row] = np.concatenate([np.asarray(b.series.get(name, [np.nan] * len(b.t)), dtype=np.float32)
                                     for b in batches])
    return zlib.compress(t.tobytes() + block.tobytes(), level=1), t


def decode_chunk(data: bytes, columns: list[str], n_samples: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    raw = zlib.decompress(data)
    t = np.frombuffer(raw, dtype=np.float64, count=n_samples)
    block = np.frombuffer(raw, dtype=np.float32, offset=8 * n_samples).reshape(len(columns), n_samples)
    return t, {name: block[i] for i, name in enumerate(columns)}
