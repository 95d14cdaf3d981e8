"""Zoomed-out telemetry from the chunks' min/max envelopes (``telemetry.load_decimated``), on SQLite and
PostgreSQL, checked against plain numpy on the samples the recorder was given: per output bucket its minimum
and maximum over the bucket's time range in the order they occurred, peaks kept, real sample values only,
at most ``max_points``; series absent from some chunks; windows cut mid-chunk; short windows read sample by
sample; chunks recorded without an envelope."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from sqlalchemy import delete, event, func, select
from sqlalchemy.orm import Session

from backend.db import TelemetryChunk, TelemetryEnvelope, TherapySession, create_db_engine, create_session_factory
from backend.recorder.chunks import SUB_BUCKETS, decode_block, decode_envelope, envelope_of
from backend.recorder.recorder import Recorder
from backend.sessions import telemetry
from devices.protocol import TelemetryBatch
from tests.backend.conftest import DemoClinic

RATE_HZ = 1000.0
BATCH = 20  # samples per batch; the recorder packs 50 batches (1 s) per chunk
SECONDS = 120
ABSENT = range(40 * 50, 60 * 50)  # batch seqs without series "z": chunks 40–59 have no such column
T0 = 12.5  # the device clock at the first sample


def _signals(seconds: float = SECONDS, seed: int = 0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE_HZ)
    t = T0 + np.arange(n) / RATE_HZ
    a = np.sin(2 * np.pi * 0.3 * t) + 0.05 * rng.normal(size=n)
    b = rng.normal(size=n)
    spikes = rng.choice(n, 40, replace=False)
    b[spikes] = rng.choice([-1.0, 1.0], 40) * rng.uniform(8, 20, 40)  # single-sample peaks
    mode = np.floor(t / 7.0) % 3  # piecewise constant: every bucket is full of ties
    gappy = np.cos(t) + 0.01 * rng.normal(size=n)
    gappy[(t % 10.0) < 2.5] = np.nan  # 2.5 s runs of NaN: whole sub-buckets, chunks and output buckets
    gappy[rng.random(n) < 0.2] = np.nan  # and scattered ones
    z = rng.normal(size=n)
    series = {"a": a, "b": b, "mode": mode, "gappy": gappy, "z": z}
    return t, {name: values.astype(np.float32) for name, values in series.items()}


def _batches(pk: int, t: np.ndarray, series: dict[str, np.ndarray]) -> Iterator[TelemetryBatch]:
    for seq in range(t.size // BATCH):
        part = slice(seq * BATCH, (seq + 1) * BATCH)
        yield TelemetryBatch(session_id=str(pk), seq=seq, t=t[part].tolist(),
                             series={name: values[part].tolist() for name, values in series.items()
                                     if not (name == "z" and seq in ABSENT)})


def _reference_series(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The samples as recorded: "z" is NaN where its chunks have no such column."""
    out = dict(series)
    z = series["z"].copy()
    z[ABSENT.start * BATCH:ABSENT.stop * BATCH] = np.nan
    out["z"] = z
    return out


@pytest.fixture
def recorded(db_url: str, demo_clinic: DemoClinic) -> Iterator[tuple[Session, int, np.ndarray, dict[str, np.ndarray]]]:
    """A stopped session recorded chunk by chunk through the recorder's own chunk insert (one commit)."""
    engine = create_db_engine(db_url)
    sessions = create_session_factory(engine)
    with sessions() as db:
        session = TherapySession(patient_id=demo_clinic.patients["P-0001"], device_id="pvsed-1",
                                 controller="stiffness_mapping", created_by_id=demo_clinic.users["clinician"],
                                 status="stopped")
        db.add(session)
        db.commit()
        pk = session.id
        t, series = _signals()
        batches = list(_batches(pk, t, series))
        recorder = Recorder(sessions)
        for first in range(0, len(batches), 50):
            recorder._insert_chunk(db, pk, batches[first:first + 50])
        db.commit()
    with sessions() as db:
        yield db, pk, t, _reference_series(series)
    engine.dispose()


class DataReads:
    """The statements that read the chunks' sample data, with their parameters."""

    def __init__(self, db: Session):
        self.statements: list[tuple[str, object]] = []
        self.engine = db.get_bind()
        event.listen(self.engine, "before_cursor_execute", self._seen)

    def _seen(self, conn, cursor, statement, parameters, context, executemany) -> None:
        if "telemetry_chunks.data" in statement:
            self.statements.append((statement, parameters))

    def close(self) -> None:
        event.remove(self.engine, "before_cursor_execute", self._seen)


def _window(t: np.ndarray, series: dict[str, np.ndarray], start: float | None, end: float | None):
    mask = np.ones(t.size, bool)
    if start is not None:
        mask &= t >= start
    if end is not None:
        mask &= t <= end
    return t[mask], {name: values[mask] for name, values in series.items()}


def _check_against_samples(t_out: np.ndarray, out: dict[str, np.ndarray], t: np.ndarray,
                           series: dict[str, np.ndarray], max_points: int) -> None:
    """Every bucket's pair is its minimum and maximum over its time range, in time order (plain numpy)."""
    assert t_out.size % 2 == 0 and 2 <= t_out.size <= max_points
    assert set(out) == set(series) and all(values.size == t_out.size for values in out.values())
    assert np.all(np.diff(t_out) >= 0) and np.all(np.diff(t_out[1::2]) > 0)
    assert np.all(t_out[1:-1:2] < t_out[2::2])  # the buckets do not overlap
    assert np.isin(t_out, t).all()  # bucket edges are sample times
    first = np.searchsorted(t, t_out[0::2])
    last = np.searchsorted(t, t_out[1::2])
    assert first[0] == 0 and last[-1] == t.size - 1 and np.all(first[1:] == last[:-1] + 1)  # every sample in one
    for name, values in series.items():
        got = out[name].reshape(-1, 2)
        for g, (a, b) in enumerate(zip(first, last)):
            part = values[a:b + 1]
            if np.isnan(part).all():
                assert np.isnan(got[g]).all(), (name, g)
                continue
            i_min, i_max = np.nanargmin(part), np.nanargmax(part)  # first occurrences
            expected = (part[min(i_min, i_max)], part[max(i_min, i_max)])
            assert tuple(got[g]) == expected, (name, g, got[g], expected)
        real = out[name][~np.isnan(out[name])]
        assert np.isin(real, values).all()  # real sample values only
        if not np.isnan(values).all():
            assert np.nanmax(out[name]) == np.nanmax(values) and np.nanmin(out[name]) == np.nanmin(values)


def test_the_recorder_writes_each_chunk_with_its_envelope(recorded) -> None:
    db, pk, _, _ = recorded
    chunks = db.execute(select(TelemetryChunk.data, TelemetryChunk.columns, TelemetryChunk.n_samples,
                               TelemetryEnvelope.data.label("envelope"))
                        .join(TelemetryEnvelope, TelemetryEnvelope.chunk_id == TelemetryChunk.id)
                        .where(TelemetryChunk.session_id == pk).order_by(TelemetryChunk.seq)).all()
    assert len(chunks) == SECONDS
    for chunk in chunks:
        t, block = decode_block(chunk.data, len(chunk.columns), chunk.n_samples)
        envelope = decode_envelope(chunk.envelope)
        assert envelope.low.shape == (len(chunk.columns), SUB_BUCKETS)
        edges = np.linspace(0, t.size, SUB_BUCKETS + 1).astype(int)
        for j, part in enumerate(np.arange(a, b) for a, b in zip(edges[:-1], edges[1:])):
            assert (envelope.t_first[j], envelope.t_last[j]) == (t[part[0]], t[part[-1]])
            for row in range(block.shape[0]):
                values = block[row, part]
                if np.isnan(values).all():
                    assert np.isnan(envelope.low[row, j]) and np.isnan(envelope.high[row, j])
                    continue
                assert (envelope.low[row, j], envelope.high[row, j]) == (np.nanmin(values), np.nanmax(values))
                assert envelope.min_first[row, j] == (np.nanargmin(values) <= np.nanargmax(values))


def test_the_recorder_thread_writes_envelopes_too(db_url: str, demo_clinic: DemoClinic) -> None:
    engine = create_db_engine(db_url)
    sessions = create_session_factory(engine)
    try:
        with sessions() as db:
            session = TherapySession(patient_id=demo_clinic.patients["P-0001"], device_id="pvsed-1",
                                     controller="stiffness_mapping", created_by_id=demo_clinic.users["clinician"],
                                     status="running")
            db.add(session)
            db.commit()
            pk = session.id
        t, series = _signals(seconds=3.3)  # 3 whole chunks and a partial one, flushed when idle
        recorder = Recorder(sessions)
        recorder.start()
        for batch in _batches(pk, t, series):
            recorder.submit_batch(batch)
        assert recorder.wait_idle(timeout=30.0)
        recorder.close()
        with sessions() as db:
            rows = db.execute(select(TelemetryChunk.n_samples, TelemetryEnvelope.data)
                              .join(TelemetryEnvelope, TelemetryEnvelope.chunk_id == TelemetryChunk.id)
                              .where(TelemetryChunk.session_id == pk).order_by(TelemetryChunk.seq)).all()
            assert sum(n for n, _ in rows) == t.size and len(rows) >= 4  # the last chunk partial
            assert [decode_envelope(blob).t_first.size for _, blob in rows] == [min(SUB_BUCKETS, n) for n, _ in rows]
            t_out, out, decimated = telemetry.load_decimated(db, pk, max_points=2)  # the review page's probe
            assert decimated and t_out.tolist() == [t[0], t[-1]]
            for name, values in series.items():
                i_min, i_max = np.nanargmin(values), np.nanargmax(values)
                assert out[name].tolist() == [values[min(i_min, i_max)], values[max(i_min, i_max)]]
    finally:
        engine.dispose()


@pytest.mark.parametrize("max_points", [2000, 1200, 501, 2])
def test_the_whole_session_from_envelopes_matches_the_samples_and_reads_no_data(recorded, max_points) -> None:
    db, pk, t, series = recorded
    reads = DataReads(db)
    try:
        t_out, out, decimated = telemetry.load_decimated(db, pk, max_points=max_points)
    finally:
        reads.close()
    assert decimated and reads.statements == []
    _check_against_samples(t_out, out, t, series, max_points)
    # the resolution asked for: buckets of 120 ms or more each hold the start of a 50 ms sub-bucket
    assert t_out.size == 2 * (max_points // 2)


def test_every_spike_survives_when_buckets_are_finer_than_spikes(recorded) -> None:
    db, pk, t, series = recorded
    t_out, out, decimated = telemetry.load_decimated(db, pk, max_points=2000)
    spikes = np.flatnonzero(np.abs(series["b"]) >= 8)
    bucket_of = np.searchsorted(t_out[1::2], t[spikes])  # each spike's output bucket
    alone = np.bincount(bucket_of)[bucket_of] == 1
    assert decimated and np.isin(series["b"][spikes[alone]], out["b"]).all()


@pytest.mark.parametrize("window", [(30.0, 110.0), (T0 + 0.0005, T0 + 119.4567), (55.25, 131.0), (-5.0, 80.0)])
def test_a_window_cut_mid_chunk_reads_only_the_cut_chunks_data(recorded, window) -> None:
    db, pk, t, series = recorded
    start, end = window
    reads = DataReads(db)
    try:
        t_out, out, decimated = telemetry.load_decimated(db, pk, start, end, max_points=1000)
    finally:
        reads.close()
    assert decimated and len(reads.statements) == 1  # one query, for the (at most two) chunks the window cuts
    statement, parameters = reads.statements[0]
    assert "telemetry_chunks.id IN" in statement and 1 <= len(parameters) <= 2
    t_w, series_w = _window(t, series, start, end)
    _check_against_samples(t_out, out, t_w, series_w, 1000)


def test_series_absent_from_some_chunks_are_nan_there(recorded, app_client, auth_headers) -> None:
    db, pk, t, series = recorded
    t_out, out, decimated = telemetry.load_decimated(db, pk, 40.0, 90.0, max_points=400)
    assert decimated and list(out) == ["a", "b", "mode", "gappy", "z"]
    first, last = t_out[0::2], t_out[1::2]
    inside = (first >= T0 + 40) & (last < T0 + 60)  # buckets within chunks 40–59, which have no "z"
    outside = (last < T0 + 40) | (first >= T0 + 60)
    z = out["z"].reshape(-1, 2)
    assert inside.sum() > 50 and np.isnan(z[inside]).all() and not np.isnan(z[outside]).any()
    _check_against_samples(t_out, out, *_window(t, series, 40.0, 90.0), 400)
    headers = auth_headers(app_client, "therapist")
    body = app_client.get(f"/api/v1/sessions/{pk}/telemetry", params={"start": 40.0, "end": 90.0, "max_points": 400},
                          headers=headers).json()
    assert body["decimated"] is True and body["t"] == t_out.tolist()
    assert [v is None for v in body["series"]["z"]] == np.isnan(out["z"]).tolist()
    assert body["series"]["a"] == out["a"].astype(float).tolist()
    assert set(body["series"]) == set(series)


def test_a_short_window_is_read_sample_by_sample(recorded) -> None:
    db, pk, t, series = recorded
    start, end = 50.3, 90.1  # 1,000 buckets of 40 ms: finer than the 50 ms sub-buckets
    reads = DataReads(db)
    try:
        t_out, out, decimated = telemetry.load_decimated(db, pk, start, end, max_points=2000)
    finally:
        reads.close()
    assert decimated and reads.statements  # the samples were read
    expected_t, expected, _ = telemetry.minmax_decimate(*_window(t, series, start, end), 2000)
    assert np.array_equal(t_out, expected_t)
    for name in series:
        assert np.array_equal(out[name], expected[name], equal_nan=True)


def test_a_window_holding_few_samples_comes_back_whole(recorded) -> None:
    db, pk, t, series = recorded
    t_out, out, decimated = telemetry.load_decimated(db, pk, 80.0, 80.9, max_points=2000)
    t_w, series_w = _window(t, series, 80.0, 80.9)
    assert not decimated and np.array_equal(t_out, t_w)
    assert set(out) == set(series) and all(np.array_equal(out[name], series_w[name], equal_nan=True) for name in series)
    t_out, out, decimated = telemetry.load_decimated(db, pk, 500.0, 600.0, max_points=2000)  # after the end
    assert not decimated and t_out.size == 0
    for start, end in [(float("nan"), None), (None, float("nan")), (-math.inf, math.inf), (90.0, 30.0)]:
        t_out, out, decimated = telemetry.load_decimated(db, pk, start, end, max_points=2000)
        expected_t, expected, expected_flag = telemetry.minmax_decimate(*telemetry.load(db, pk, start, end), 2000)
        assert decimated == expected_flag and t_out.size == expected_t.size, (start, end)


@pytest.mark.parametrize("missing", ["all", "every_third"])
def test_chunks_recorded_without_an_envelope_give_the_same_plot(recorded, missing) -> None:
    db, pk, t, series = recorded
    windows = [(None, None, 2000), (30.0, 110.0, 1000), (T0, T0 + 119.0, 600)]
    before = [telemetry.load_decimated(db, pk, start, end, max_points=m) for start, end, m in windows]
    ids = db.scalars(select(TelemetryChunk.id).where(TelemetryChunk.session_id == pk)
                     .order_by(TelemetryChunk.seq)).all()
    gone = ids if missing == "all" else ids[::3]
    db.execute(delete(TelemetryEnvelope).where(TelemetryEnvelope.chunk_id.in_(gone)))
    db.commit()
    assert db.scalar(select(func.count()).select_from(TelemetryEnvelope)) == len(ids) - len(gone)
    for (start, end, max_points), (t_b, out_b, dec_b) in zip(windows, before):
        t_out, out, decimated = telemetry.load_decimated(db, pk, start, end, max_points=max_points)
        assert decimated == dec_b and np.array_equal(t_out, t_b)
        for name in series:
            assert np.array_equal(out[name], out_b[name], equal_nan=True), name
        t_w, series_w = _window(t, series, start, end)
        _check_against_samples(t_out, out, t_w, series_w, max_points)


def test_a_session_without_chunks_and_envelopes_computed_of_partial_chunks(db_session: Session) -> None:
    assert telemetry.load_decimated(db_session, 12345, max_points=2000)[0].size == 0
    t = np.array([0.0])
    envelope = envelope_of(t, np.array([[np.nan], [3.0]], np.float32), k=SUB_BUCKETS)
    assert envelope.t_first.tolist() == [0.0] and envelope.t_last.tolist() == [0.0]
    assert np.isnan(envelope.low[0, 0]) and envelope.high[1, 0] == 3.0 and envelope.min_first.all()


def test_the_backfill_gives_old_chunks_the_envelopes_the_recorder_would_have_written(recorded) -> None:
    from backend.recorder.backfill import backfill, count_missing

    db, pk, _, _ = recorded
    written = dict(db.execute(select(TelemetryEnvelope.chunk_id, TelemetryEnvelope.data)).all())
    gone = sorted(written)[::3]
    db.execute(delete(TelemetryEnvelope).where(TelemetryEnvelope.chunk_id.in_(gone)))
    db.commit()
    assert count_missing(db) == len(gone)
    calls: list[tuple[int, int]] = []
    added = backfill(create_session_factory(db.get_bind()), lambda done, total: calls.append((done, total)), batch=7)
    assert added == len(gone) and calls[-1] == (len(gone), len(gone))
    assert [done for done, _ in calls] == sorted(done for done, _ in calls) and len(calls) == math.ceil(len(gone) / 7)
    db.expire_all()
    assert dict(db.execute(select(TelemetryEnvelope.chunk_id, TelemetryEnvelope.data)).all()) == written
    assert count_missing(db) == 0 and backfill(create_session_factory(db.get_bind())) == 0  # again: nothing to do
