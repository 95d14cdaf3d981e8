"""Min/max decimation of recorded telemetry keeps every bucket's extremes (so peaks survive)."""

from __future__ import annotations

import numpy as np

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
