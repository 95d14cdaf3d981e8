"""Reviewing a recorded session through the real server: the plot's telemetry and the CSV export.

A 30-minute session at 1 kHz in the widest controller's recording columns (``stiffness_mapping``, 34
series; the same session shape as ``recorder_load``) is stored as the recorder stores it (50 batches of 20
samples packed into 1 s chunks, 1,800 of them, each with its min/max envelope) in PostgreSQL and in SQLite.
The backend then runs as the launcher starts it (uvicorn, one process, bus and viewer off) and is asked over
HTTP, signed in:

- ``GET /api/v1/sessions/{id}/telemetry?max_points=2000`` (the review page's plot; goal ≤ 300 ms), once
  cold then ``repeats`` times: p50 / min / max, and the same steps in-process without HTTP
  (``telemetry.load_decimated``, the route's read, and ``as_json_lists``; ``path`` says whether it reads
  the envelopes or the samples) to say where the time goes, with the sample path for comparison
  (``telemetry.load`` from the database then ``minmax_decimate``: what the route did before envelopes);
  then the same for a zoom, ``?start=&end=`` a window of one minute in the middle of the session
  (``telemetry_zoom``; a third of the session when it is shorter than three minutes); at the end, once the
  export is measured, the envelopes are deleted and the whole session read once more in-process
  (``without_envelopes_ms``: a session recorded before envelopes, whose envelopes are computed from the
  samples);
- ``GET /api/v1/sessions/{id}/export.csv`` streamed for at most ``export_s`` seconds: rows/s, MB/s, time to
  the first byte, and the whole export's time at that rate when it did not finish.

Baselines, measured in the same run on the same data in memory: the chunk codec alone (``decode_chunk`` of
every chunk and the concatenation ``telemetry.load`` does), the decimation alone (``minmax_decimate`` of
the decoded arrays to 2,000 points), the envelopes alone (``decode_envelope`` of every chunk's envelope and
their merge into 1,000 buckets), and the CSV writer alone (``write_rows`` into a string).

``python -m benchmarks --only review [--quick]``.
"""

from __future__ import annotations

import io
import time

import numpy as np

from benchmarks import clinic

CONTROLLER = "stiffness_mapping"
RATE_HZ = 1000.0
BATCH_SAMPLES = 20
CHUNK_BATCHES = 50
MAX_POINTS = 2000
ZOOM_S = 60.0  # the zoomed window's length, s
GOAL_TELEMETRY_MS = 300.0


def _section(message: str) -> None:
    clinic.progress("review", message)


def _store_session(sessionmaker, controller: str, minutes: float) -> tuple[int, list[bytes], list[bytes], int]:
    """A stopped session with ``minutes`` of telemetry, chunked as the recorder does; returns (id, the
    chunks' bytes, their envelopes' bytes, samples)."""
    from backend.db.base import utcnow
    from backend.db.models import TelemetryChunk, TelemetryEnvelope, TherapySession
    from backend.recorder.chunks import encode_block, encode_envelope, envelope_of, pack_batches
    from devices.protocol import TelemetryBatch
    from devices.protocol.columns import column_names

    names = column_names(controller)
    (pk,) = clinic.new_sessions(sessionmaker, 1, controller, device_id="bench-review", status="running")
    per_chunk = BATCH_SAMPLES * CHUNK_BATCHES
    chunks = int(round(minutes * 60 * RATE_HZ / per_chunk))
    blobs: list[bytes] = []
    envelopes: list[bytes] = []
    with sessionmaker() as db:
        for c in range(chunks):
            t = (c * per_chunk + np.arange(per_chunk)) / RATE_HZ
            data = clinic.signals(names, t, seed=c)
            batches = [TelemetryBatch(session_id=str(pk), seq=c * CHUNK_BATCHES + b,
                                      t=t[b * BATCH_SAMPLES:(b + 1) * BATCH_SAMPLES].tolist(),
                                      series={n: data[n][b * BATCH_SAMPLES:(b + 1) * BATCH_SAMPLES].tolist()
                                              for n in names})
                       for b in range(CHUNK_BATCHES)]
            tt, block = pack_batches(batches, names)
            blob, envelope = encode_block(tt, block), encode_envelope(envelope_of(tt, block))
            blobs.append(blob)
            envelopes.append(envelope)
            db.add(TelemetryChunk(session_id=pk, seq=batches[0].seq, last_seq=batches[-1].seq, t0=float(tt[0]),
                                  t1=float(tt[-1]), n_samples=int(tt.size), columns=names, data=blob,
                                  envelope=TelemetryEnvelope(data=envelope)))
            if c % 100 == 99:
                db.commit()
        session = db.get(TherapySession, pk)
        session.sample_count, session.last_seq = chunks * per_chunk, chunks * CHUNK_BATCHES - 1
        session.status, session.stopped_at = "stopped", utcnow()
        db.commit()
    return pk, blobs, envelopes, chunks * per_chunk


def _baselines(blobs: list[bytes], envelopes: list[bytes], controller: str,
               writer_s: float) -> tuple[dict, dict, np.ndarray, dict]:
    from backend.recorder.chunks import decode_chunk, decode_envelope
    from backend.sessions import telemetry
    from devices.protocol.columns import column_names
    from devices.protocol.recording import write_rows

    names = column_names(controller)
    n = BATCH_SAMPLES * CHUNK_BATCHES  # samples per chunk
    t0 = time.perf_counter()
    decoded = [decode_chunk(blob, names, n) for blob in blobs]
    t = np.concatenate([chunk_t for chunk_t, _ in decoded])
    series = {name: np.concatenate([s[name] for _, s in decoded]) for name in names}
    codec_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    telemetry.minmax_decimate(t, series, MAX_POINTS)
    decimate_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    parts = [(names, decode_envelope(blob)) for blob in envelopes]
    telemetry._combine(parts, names, float(t[0]), (float(t[-1]) - float(t[0])) / (MAX_POINTS // 2), MAX_POINTS // 2)
    envelopes_s = time.perf_counter() - t0
    buffer, rows, size = io.StringIO(), 0, 0
    t0 = time.perf_counter()
    for chunk_t, chunk in decoded:
        rows += write_rows(buffer, controller, chunk_t, chunk)
        size += len(buffer.getvalue().encode())
        buffer.seek(0)
        buffer.truncate()
        if time.perf_counter() - t0 >= writer_s:
            break
    writer_wall = time.perf_counter() - t0
    writer = {"rows": rows, "rows_per_s": round(rows / writer_wall, 1), "mb_per_s": round(size / writer_wall / 1e6, 3)}
    return ({"codec_decode_all_ms": round(codec_s * 1e3, 1), "decimate_alone_ms": round(decimate_s * 1e3, 1),
             "codec_plus_decimate_ms": round((codec_s + decimate_s) * 1e3, 1),
             "envelopes_decode_and_merge_ms": round(envelopes_s * 1e3, 1)}, writer, t, series)


def _zoom_window(minutes: float) -> tuple[float, float]:
    duration = minutes * 60.0
    length = min(ZOOM_S, duration / 3.0)
    start = round((duration - length) / 2.0, 3)
    return start, start + length


def _in_process(sessionmaker, pk: int, minutes: float, start: float | None = None,
                end: float | None = None) -> dict:
    """The route's steps without HTTP, on the same database, and the sample path for comparison."""
    from backend.recorder.chunks import SUB_BUCKETS
    from backend.sessions import telemetry

    window = (end - start) if start is not None else minutes * 60.0
    sub_bucket_s = BATCH_SAMPLES * CHUNK_BATCHES / RATE_HZ / SUB_BUCKETS
    with sessionmaker() as db:
        t0 = time.perf_counter()
        t_d, s_d, _ = telemetry.load_decimated(db, pk, start, end, MAX_POINTS)
        t1 = time.perf_counter()
        telemetry.as_json_lists(t_d, s_d)
        t2 = time.perf_counter()
        t, series = telemetry.load(db, pk, start, end)
        t3 = time.perf_counter()
        telemetry.minmax_decimate(t, series, MAX_POINTS)
        t4 = time.perf_counter()
    return {"path": "envelopes" if window / (MAX_POINTS // 2) >= sub_bucket_s else "samples",
            "load_decimated_ms": round((t1 - t0) * 1e3, 1), "to_json_lists_ms": round((t2 - t1) * 1e3, 1),
            "sample_path": {"load_from_database_ms": round((t3 - t2) * 1e3, 1),
                            "decimate_ms": round((t4 - t3) * 1e3, 1)}}


def _without_envelopes(sessionmaker, pk: int) -> float:
    """Delete the session's envelopes (as if recorded before them), then time the route's read once, ms."""
    from sqlalchemy import delete, select

    from backend.db.models import TelemetryChunk, TelemetryEnvelope
    from backend.sessions import telemetry

    with sessionmaker() as db:
        db.execute(delete(TelemetryEnvelope).where(TelemetryEnvelope.chunk_id.in_(
            select(TelemetryChunk.id).where(TelemetryChunk.session_id == pk))))
        db.commit()
        t0 = time.perf_counter()
        telemetry.load_decimated(db, pk, None, None, MAX_POINTS)
        return round((time.perf_counter() - t0) * 1e3, 1)


def _telemetry_requests(server: clinic.Server, pk: int, repeats: int, start: float | None = None,
                        end: float | None = None) -> dict:
    import httpx

    path = f"/api/v1/sessions/{pk}/telemetry"
    params = {"max_points": MAX_POINTS} | ({} if start is None else {"start": start, "end": end})
    times, size, body = [], 0, {}
    with httpx.Client(base_url=server.url, headers=server.headers, timeout=120.0) as client:
        for _ in range(1 + repeats):
            t0 = time.perf_counter()
            response = client.get(path, params=params)
            times.append(time.perf_counter() - t0)
            response.raise_for_status()
            size = len(response.content)
            body = response.json()
    warm = np.array(times[1:]) * 1e3
    return {"first_ms": round(times[0] * 1e3, 1), "repeats": repeats, "p50_ms": round(float(np.median(warm)), 1),
            "min_ms": round(float(warm.min()), 1), "max_ms": round(float(warm.max()), 1),
            "response_bytes": size, "points": len(body.get("t", [])), "series": len(body.get("series", {})),
            "decimated": bool(body.get("decimated"))}


def _export(server: clinic.Server, pk: int, samples: int, export_s: float) -> dict:
    import httpx

    rows = size = 0
    complete = False
    with httpx.Client(base_url=server.url, headers=server.headers, timeout=120.0) as client:
        t0 = time.perf_counter()
        first_byte = None
        with client.stream("GET", f"/api/v1/sessions/{pk}/export.csv") as response:
            response.raise_for_status()
            for piece in response.iter_bytes():
                if first_byte is None:
                    first_byte = time.perf_counter() - t0
                size += len(piece)
                rows += piece.count(b"\n")
                if time.perf_counter() - t0 >= export_s:
                    break
            else:
                complete = True
        wall = time.perf_counter() - t0
    preamble_lines = 0
    if complete:  # every line but the samples' is the preamble (metadata lines and the header)
        preamble_lines = rows - samples
    data_rows = rows - preamble_lines
    rate = data_rows / wall if wall > 0 else 0.0
    return {"complete": complete, "rows": data_rows, "megabytes": round(size / 1e6, 3), "seconds": round(wall, 3),
            "rows_per_s": round(rate, 1), "mb_per_s": round(size / wall / 1e6, 3),
            "first_byte_ms": round((first_byte or 0.0) * 1e3, 1),
            "whole_export_s": round(wall if complete else samples / rate, 1) if rate > 0 else None}


def _one(kind: str, minutes: float, controller: str, repeats: int, export_s: float) -> dict:
    from backend.db import create_db_engine, create_session_factory
    from devices.protocol.columns import column_names

    with clinic.database(kind) as url:
        if url is None:
            return {"skipped": "PostgreSQL did not answer"}
        with clinic.clinic_server(url) as server:
            engine = create_db_engine(url)
            sessionmaker = create_session_factory(engine)
            try:
                _section(f"{kind}: storing {minutes:g} min of {controller} at {RATE_HZ:g} Hz…")
                t0 = time.perf_counter()
                pk, blobs, envelopes, samples = _store_session(sessionmaker, controller, minutes)
                store_s = time.perf_counter() - t0
                _section(f"{kind}: {samples} samples in {len(blobs)} chunks ({sum(map(len, blobs)) / 1e6:.0f} MB) "
                         f"stored in {store_s:.1f} s; GET telemetry…")
                result = {"database": kind, "controller": controller, "columns": len(column_names(controller)),
                          "minutes": minutes, "samples": samples, "chunks": len(blobs),
                          "chunk_megabytes": round(sum(map(len, blobs)) / 1e6, 1),
                          "envelope_megabytes": round(sum(map(len, envelopes)) / 1e6, 2),
                          "telemetry": _telemetry_requests(server, pk, repeats)}
                result["telemetry"]["in_process"] = _in_process(sessionmaker, pk, minutes)
                start, end = _zoom_window(minutes)
                zoom = _telemetry_requests(server, pk, repeats, start, end)
                zoom["window_s"] = [start, end]
                zoom["in_process"] = _in_process(sessionmaker, pk, minutes, start, end)
                zoom["goal_ms"] = GOAL_TELEMETRY_MS
                zoom["meets_goal"] = bool(zoom["p50_ms"] <= GOAL_TELEMETRY_MS)
                result["telemetry_zoom"] = zoom
                baseline, writer, _, _ = _baselines(blobs, envelopes, controller, min(export_s, 5.0))
                result["baseline_in_memory"] = baseline
                tel = result["telemetry"]
                tel["goal_ms"] = GOAL_TELEMETRY_MS
                tel["meets_goal"] = bool(tel["p50_ms"] <= GOAL_TELEMETRY_MS)
                tel["vs_codec_plus_decimate"] = round(tel["p50_ms"] / max(baseline["codec_plus_decimate_ms"], 1e-3), 2)
                tel["vs_envelopes_in_memory"] = round(tel["p50_ms"] / max(baseline["envelopes_decode_and_merge_ms"],
                                                                      1e-3), 2)
                _section(f"{kind}: telemetry p50 {tel['p50_ms']} ms (first {tel['first_ms']} ms), zoomed to "
                         f"{end - start:g} s {zoom['p50_ms']} ms; CSV export for at "
                         f"most {export_s:g} s…")
                export = _export(server, pk, samples, export_s)
                export["csv_writer_alone"] = writer
                export["vs_csv_writer_alone"] = round(export["rows_per_s"] / max(writer["rows_per_s"], 1e-9), 2)
                result["export_csv"] = export
                tel["in_process"]["without_envelopes_ms"] = _without_envelopes(sessionmaker, pk)
                result["machine_load"] = clinic.machine_load()
                _section(f"{kind}: export {export['rows_per_s']:.0f} rows/s, {export['mb_per_s']} MB/s "
                         f"(writer alone {writer['rows_per_s']:.0f} rows/s)")
            finally:
                engine.dispose()
    return result


def run(minutes: float = 30.0, controller: str = CONTROLLER, repeats: int = 5, export_s: float = 15.0,
        databases: tuple[str, ...] = ("postgres", "sqlite")) -> dict:
    results = {}
    for kind in databases:
        began = time.monotonic()
        results[kind] = _one(kind, minutes, controller, repeats, export_s)
        results[kind]["duration_s"] = round(time.monotonic() - began, 1)
    return results
