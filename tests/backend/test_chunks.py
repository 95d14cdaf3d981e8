"""The telemetry chunk format's envelope (backend/recorder/chunks.py): each sub-bucket's times and per series
its minimum, maximum and their order, against plain numpy; its bytes round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from backend.recorder.chunks import (
    SUB_BUCKETS,
    decode_envelope,
    decode_envelopes,
    encode_envelope,
    envelope_of,
    first_extremes,
)


def _block(n: int, c: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = 100.0 + np.arange(n) * 0.002
    block = rng.normal(size=(c, n)).astype(np.float32)
    block[0] = np.nan  # a series with no value
    block[1, rng.random(n) < 0.5] = np.nan
    block[2] = np.round(block[2])  # ties
    return t, block


@pytest.mark.parametrize(("n", "k"), [(1000, 10), (997, 10), (7, 10), (1, 10), (500, 1), (1000, 33)])
def test_each_sub_bucket_holds_its_times_extremes_and_their_order(n: int, k: int) -> None:
    t, block = _block(n, 5, seed=n + k)
    envelope = envelope_of(t, block, k)
    edges = np.linspace(0, n, min(k, n) + 1).astype(int)  # sizes differing by at most one
    parts = [np.arange(a, b) for a, b in zip(edges[:-1], edges[1:])]
    assert envelope.t_first.shape == (len(parts),) and envelope.low.shape == (5, len(parts))
    for j, part in enumerate(parts):
        assert envelope.t_first[j] == t[part[0]] and envelope.t_last[j] == t[part[-1]]
        for row in range(5):
            values = block[row, part]
            if np.isnan(values).all():
                assert np.isnan(envelope.low[row, j]) and np.isnan(envelope.high[row, j])
                continue
            assert envelope.low[row, j] == np.nanmin(values) and envelope.high[row, j] == np.nanmax(values)
            assert envelope.min_first[row, j] == (np.nanargmin(values) <= np.nanargmax(values))


def test_envelope_bytes_round_trip_and_decode_together() -> None:
    envelopes = [envelope_of(*_block(1000, 34, seed=s)) for s in range(3)]
    blobs = [encode_envelope(e) for e in envelopes]
    assert len(blobs[0]) == 6 + 16 * SUB_BUCKETS + 8 * 34 * SUB_BUCKETS + (34 * SUB_BUCKETS + 7) // 8  # 5,851 B
    for envelope, blob in zip(envelopes, blobs):
        back = decode_envelope(blob)
        for field in ("t_first", "t_last", "low", "high", "min_first"):
            assert np.array_equal(getattr(back, field), getattr(envelope, field), equal_nan=True), field
    together = decode_envelopes(blobs)
    assert np.array_equal(together.t_first, np.concatenate([e.t_first for e in envelopes]))
    for field in ("low", "high", "min_first"):
        assert np.array_equal(getattr(together, field), np.concatenate([getattr(e, field) for e in envelopes], axis=1),
                              equal_nan=True), field


def test_envelopes_of_other_layouts_or_versions_are_refused() -> None:
    wide = encode_envelope(envelope_of(*_block(1000, 4, seed=1)))
    short = encode_envelope(envelope_of(*_block(5, 4, seed=1)))  # 5 sub-buckets
    with pytest.raises(ValueError, match="different layouts"):
        decode_envelopes([wide, short])
    with pytest.raises(ValueError, match="version"):
        decode_envelope(b"\x02\x00" + wide[2:])


def test_first_extremes_are_first_occurrences_and_skip_nan() -> None:
    values = np.array([np.nan, 2.0, 1.0, 1.0, 5.0, 5.0, np.nan, np.nan, 3.0, -1.0, -1.0, 4.0])
    starts = np.array([0, 6, 8])
    i_min, i_max = first_extremes(values, starts)
    assert i_min.tolist() == [2, 6, 9] and i_max.tolist() == [4, 6, 11]  # all-NaN bucket: its first index
