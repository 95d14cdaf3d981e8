"""Min/max decimation of recorded telemetry keeps every bucket's extremes (so peaks survive)."""

from __future__ import annotations

import numpy as np
import pytest

from backend.sessions.telemetry import minmax_decimate


def test_short_series_are_returned_untouched():
    t = np.arange(10.0)
    out_t, out, decimated = minmax_decimate(t, {"x": t.astype(np.float32)}, 100)
    assert not decimated and out_t is t


def test_peaks_survive_and_the_size_is_bounded():
    rng = np.random.default_rng(0)
    t = np.arange(100_000) * 0.002
    x = rng.normal(size=t.size).astype(np.float32)
    x[12_345], x[67_890] = 40.0, -40.0
    out_t, out, decimated = minmax_decimate(t, {"x": x}, 1000)
    assert decimated and out_t.size == 1000 and out["x"].size == 1000
    assert out["x"].max() == 40.0 and out["x"].min() == -40.0
    assert np.all(np.diff(out_t) >= 0)
    # every bucket's true min and max are present
    edges = np.linspace(0, t.size, 501).astype(int)
    for i in range(500):
        chunk = x[edges[i]:edges[i + 1]]
        assert set(out["x"][2 * i:2 * i + 2]) == {chunk.min(), chunk.max()}


def test_nan_gaps_do_not_hide_real_values():
    t = np.arange(1000.0)
    x = np.full(1000, np.nan, np.float32)
    x[500] = 3.0
    _, out, _ = minmax_decimate(t, {"x": x}, 10)
    assert 3.0 in out["x"]


def _loop_minmax_decimate(t, series, max_points):
    """The implementation before vectorisation (a Python loop over buckets × series), kept as the reference."""
    n = t.size
    if n <= max_points or max_points < 2:
        return t, series, False
    buckets = max_points // 2
    edges = np.linspace(0, n, buckets + 1).astype(int)
    first, last = edges[:-1], edges[1:] - 1
    t_out = np.empty(2 * buckets)
    t_out[0::2], t_out[1::2] = t[first], t[last]
    out = {}
    for name, values in series.items():
        filled = np.where(np.isnan(values), np.inf, values)
        i_min = np.array([a + int(np.argmin(filled[a:b + 1])) for a, b in zip(first, last)])
        filled = np.where(np.isnan(values), -np.inf, values)
        i_max = np.array([a + int(np.argmax(filled[a:b + 1])) for a, b in zip(first, last)])
        low, high = np.minimum(i_min, i_max), np.maximum(i_min, i_max)
        pair = np.empty(2 * buckets, dtype=values.dtype)
        pair[0::2], pair[1::2] = values[low], values[high]
        out[name] = pair
    return t_out, out, True


@pytest.mark.parametrize("seed", range(12))
def test_the_vectorised_decimation_equals_the_loop_it_replaced(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 30_000))
    max_points = int(rng.integers(2, 2 * n))
    t = np.cumsum(rng.uniform(0.0005, 0.0015, n))
    series = {
        "normal": rng.normal(size=n).astype(np.float32),
        "ties": rng.integers(-2, 3, n).astype(np.float32),  # many equal values: first occurrences decide
        "sparse": np.where(rng.random(n) < 0.9, np.nan, rng.normal(size=n)).astype(np.float32),
        "nan": np.full(n, np.nan, np.float32),
        "runs": np.where((np.arange(n) // max(1, n // 7)) % 2 == 0, np.nan, rng.normal(size=n)),  # float64
        "constant": np.full(n, 3.25, np.float32),
    }
    expected_t, expected, expected_flag = _loop_minmax_decimate(t, series, max_points)
    got_t, got, flag = minmax_decimate(t, series, max_points)
    assert flag == expected_flag and np.array_equal(got_t, expected_t)
    for name in series:
        assert got[name].dtype == expected[name].dtype
        assert np.array_equal(got[name], expected[name], equal_nan=True), name


def test_the_vectorised_decimation_on_the_live_batches_edge_sizes():
    rng = np.random.default_rng(7)
    for n in (3, 4, 5, 20, 21, 1000):
        for max_points in (2, 3, 4, n - 1):
            if max_points < 2:
                continue
            t = np.arange(n) * 0.001
            x = rng.normal(size=n)
            x[rng.random(n) < 0.3] = np.nan
            a = _loop_minmax_decimate(t, {"x": x}, max_points)
            b = minmax_decimate(t, {"x": x}, max_points)
            assert a[2] == b[2] and np.array_equal(a[0], b[0]) and np.array_equal(a[1]["x"], b[1]["x"], equal_nan=True)
