"""The live hub's fan-out and its decimated telemetry for plots (no bus: batches are handed in directly)."""

from __future__ import annotations

import asyncio
import json
import math

import msgspec
import numpy as np
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from backend.live.hub import LiveHub, telemetry_message
from backend.sessions.telemetry import decimate_to_rate
from devices.protocol import TelemetryBatch


def _batch(n: int = 10, rate_hz: float = 500.0, seq: int = 0) -> TelemetryBatch:
    t = [seq * n / rate_hz + i / rate_hz for i in range(n)]
    angle = [math.sin(2 * math.pi * 3 * x) for x in t]
    spike = [0.0] * n
    spike[n // 3] = 9.0  # a one-sample peak: decimation must keep it
    return TelemetryBatch(session_id="7", seq=seq, t=t, series={"angle": angle, "torque": spike,
                                                               "unset": [math.nan] * n})


def test_decimation_keeps_the_rate_the_peaks_and_the_order() -> None:
    batch = _batch(n=50, rate_hz=1000.0)  # 50 ms
    t, series = decimate_to_rate(batch.t, batch.series, max_rate_hz=100.0)
    assert len(t) == 4  # 100 samples/s × 50 ms, in min/max pairs
    assert t == sorted(t) and t[0] == batch.t[0] and t[-1] == batch.t[-1]
    assert max(series["torque"]) == 9.0 and min(series["torque"]) == 0.0
    assert max(series["angle"]) == pytest.approx(max(batch.series["angle"]))
    assert min(series["angle"]) == pytest.approx(min(batch.series["angle"]))
    assert series["unset"] == [None] * 4  # NaN ("no value") becomes null, as everywhere in the API


def test_a_batch_slower_than_the_rate_comes_through_whole() -> None:
    batch = _batch(n=10, rate_hz=500.0)
    t, series = decimate_to_rate(batch.t, batch.series, max_rate_hz=1000.0)
    assert t == batch.t and series["torque"] == batch.series["torque"]
    t, _ = decimate_to_rate(batch.t, batch.series, max_rate_hz=1.0)
    assert len(t) == 2  # never fewer than one min/max pair


def test_each_subscriber_gets_its_own_rate_and_every_event() -> None:
    async def run() -> tuple[list[dict], list[dict]]:
        hub = LiveHub()
        hub.bind(asyncio.get_running_loop())
        full, slow = hub.subscribe("7"), hub.subscribe("7", max_rate_hz=100.0)
        other = hub.subscribe("8")
        for seq in range(3):
            hub.publish_batch(_batch(seq=seq))
        hub.publish_status("7", "stopped")
        await asyncio.sleep(0.05)
        assert other.empty()
        drain = lambda q: [json.loads(q.get_nowait()) for _ in range(q.qsize())]  # noqa: E731
        return drain(full), drain(slow)

    full, slow = asyncio.run(run())
    assert [m["type"] for m in full] == [m["type"] for m in slow] == ["telemetry"] * 3 + ["status"]
    assert [len(m["t"]) for m in full[:3]] == [10, 10, 10] and "decimated" not in full[0]
    assert [len(m["t"]) for m in slow[:3]] == [2, 2, 2] and slow[0]["decimated"] is True
    assert [m["seq"] for m in slow[:3]] == [0, 1, 2]
    assert max(slow[0]["series"]["torque"]) == 9.0


def test_the_live_socket_refuses_a_rate_out_of_range(app_client: TestClient, demo_clinic) -> None:
    with pytest.raises(WebSocketDisconnect) as info:
        with app_client.websocket_connect("/api/v1/sessions/1/live?token=x&max_rate_hz=0.5") as ws:
            ws.receive_json()
    assert info.value.code == 4422
    assert info.value.reason == "max_rate_hz must be between 1 and 10000, not 0.5"


def test_decimation_of_a_long_batch_matches_minmax_pairs_in_numpy() -> None:
    rng = np.random.default_rng(3)
    t = list(np.arange(200) / 1000.0)
    values = list(rng.normal(size=200))
    times, series = decimate_to_rate(t, {"x": values}, max_rate_hz=50.0)
    assert len(times) == 10
    buckets = np.array_split(np.asarray(values), 5)  # the reference: each bucket's extremes in time order
    expected = [v for b in buckets for v in sorted((b.min(), b.max()), key=lambda x: list(b).index(x))]
    assert series["x"] == pytest.approx(expected)


def test_the_telemetry_message_carries_the_wall_time_of_its_last_sample() -> None:
    batch = msgspec.structs.replace(_batch(n=50, rate_hz=1000.0), wall_time=1.7e9)
    full = telemetry_message(batch)
    assert full["wall_time"] == 1.7e9 and full["t"][-1] == batch.t[-1]
    slow = telemetry_message(batch, max_rate_hz=100.0)
    # whatever the decimation keeps, wall_time - (t[-1] - t[i]) is still sample i's wall time
    assert slow["wall_time"] - (slow["t"][-1] - slow["t"][0]) == pytest.approx(1.7e9 - (batch.t[-1] - batch.t[0]))
    assert telemetry_message(_batch())["wall_time"] == 0.0  # a runtime that does not stamp: unknown
