"""Recording a 30-minute session and reading it back, on SQLite and PostgreSQL.

A 500 Hz session of the TPI columns (14 series) is fed to the real ``Recorder`` batch by batch, then read
back through ``backend.sessions.telemetry.load`` and decimated for a plot. The baseline, measured in the
same run, is the chunk codec alone (encode + decode the same data without a database), so the ratios say
what the database adds.
"""

from __future__ import annotations

import time
import uuid

import numpy as np

from backend.db import create_db_engine, create_session_factory
from backend.db.migrate import upgrade_head
from backend.db.models import Patient, TherapySession, User
from backend.recorder.chunks import decode_chunk, encode_chunk
from backend.recorder.recorder import Recorder
from backend.sessions import telemetry
from devices.protocol import TelemetryBatch
from devices.protocol.columns import column_names

RATE_HZ = 500.0
BATCH = 10


def _batches(minutes: float) -> list[TelemetryBatch]:
    names = column_names("tpi")
    n = int(minutes * 60 * RATE_HZ)
    rng = np.random.default_rng(0)
    t = np.arange(n) / RATE_HZ
    data = {name: np.sin(t * (i + 1) * 0.3) + 0.01 * rng.normal(size=n) for i, name in enumerate(names)}
    return [TelemetryBatch(session_id="1", seq=k, t=t[i:i + BATCH].tolist(),
                           series={name: data[name][i:i + BATCH].tolist() for name in names})
            for k, i in enumerate(range(0, n, BATCH))]


def _seed_session(url: str) -> int:
    engine = create_db_engine(url)
    with create_session_factory(engine)() as db:
        user = User(username=f"bench-{uuid.uuid4().hex[:6]}", full_name="", role="clinician", password_hash="x")
        patient = Patient(code=f"B-{uuid.uuid4().hex[:6]}", full_name="Bench", height_m=1.7, mass_kg=70,
                          forearm_length_m=0.45, affected_side="left")
        db.add_all([user, patient])
        db.flush()
        session = TherapySession(patient_id=patient.id, device_id="bench", controller="tpi", params={},
                                 status="running", created_by_id=user.id)
        db.add(session)
        db.commit()
        pk = session.id
    engine.dispose()
    return pk


def run(database_url: str, minutes: float = 30.0) -> dict:
    upgrade_head(database_url)
    pk = _seed_session(database_url)
    batches = [TelemetryBatch(session_id=str(pk), seq=b.seq, t=b.t, series=b.series) for b in _batches(minutes)]
    names = list(batches[0].series)
    samples = sum(len(b.t) for b in batches)

    t0 = time.perf_counter()  # baseline: the chunk codec alone, 50 batches a chunk
    for i in range(0, len(batches), 50):
        run_ = batches[i:i + 50]
        data, t = encode_chunk(run_, names)
        decode_chunk(data, names, t.size)
    codec_s = time.perf_counter() - t0

    engine = create_db_engine(database_url)
    recorder = Recorder(create_session_factory(engine))
    recorder.start()
    t0 = time.perf_counter()
    for batch in batches:
        recorder.submit_batch(batch)
    recorder.wait_idle(timeout=600)
    write_s = time.perf_counter() - t0
    recorder.close()

    with create_session_factory(engine)() as db:
        t0 = time.perf_counter()
        t, series = telemetry.load(db, pk)
        load_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        telemetry.minmax_decimate(t, series, 4000)
        decimate_s = time.perf_counter() - t0
        size = db.get(TherapySession, pk).sample_count
    engine.dispose()
    assert t.size == samples == size, (t.size, samples, size)
    return {
        "database": database_url.split(":")[0], "minutes": minutes, "samples": samples, "columns": len(names),
        "codec_baseline_s": round(codec_s, 3), "record_s": round(write_s, 3), "reload_s": round(load_s, 3),
        "decimate_to_4000_s": round(decimate_s, 3),
        "record_vs_codec": round(write_s / codec_s, 2), "reload_vs_codec": round(load_s / codec_s, 2),
        "realtime_factor_of_recording": round(minutes * 60 / write_s, 1),
    }
