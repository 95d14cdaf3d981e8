"""Recording under load: N concurrent 1 kHz sessions through a real Zenoh router into PostgreSQL.

The path is the one telemetry takes in ``make run``: a publisher process puts ``TelemetryBatch``es on
``rehab/session/<id>/telemetry`` as the control runtime does (``controllers.runtime``: one batch of 20
samples per 20 ms at 1 kHz, ``TELEMETRY_RATE_HZ`` = 50, default publication options), through
``python -m devices.protocol.router``, to the backend's ``BusBridge`` (its FIFO channel and drain thread
decode each batch) and the real ``backend.recorder.recorder.Recorder``, which writes ~1 s chunks into
PostgreSQL. The bridge feeds the recorder only (the backend also feeds the live hub, which only forwards
to open WebSockets; none here).

The columns are ``stiffness_mapping``'s (34 series, the widest controller of ``devices.protocol.columns``:
more than the 24 channels the product names, so a harder load), with smooth signals and sensor noise.
Sessions are paced in real time, their starts spread over one second (runtimes are not synchronised, so
their chunks fall due at different moments), for ``seconds`` per step and N = 1, 5, 10, 20, 30
concurrent sessions. The backend side is measured in this process; PostgreSQL's CPU is read from the
backends serving the benchmark's database.

Figures per N:
- ``offered_samples_per_s`` (what the publisher put on the bus) and ``ingested_samples_per_s`` (what the
  recorder committed), each the slope of its counter while every session publishes, after the first 2 s,
  so the recorder's constant ~1 s chunking lag does not count as falling behind; ``ingest_vs_offered``;
- ``backlog_s``: published − committed, in seconds of data of all sessions (max while every session
  publishes, at the end, and its growth in s of data per s); bounded when it stays under
  ``BACKLOG_BOUND_S`` (a chunk fills for 1 s, a partial one waits ``FLUSH_AFTER_S``, then its write);
- ``drain_s``: after the publisher stops, until every published sample is committed;
- ``chunk_age_at_commit_s``: for each chunk committed while every session publishes, commit time − the
  time its last batch was due at the publisher (one clock, CLOCK_MONOTONIC): p50 / p99 / max and growth;
- ``keeps_up``: chunk age and backlog stay under ``BACKLOG_BOUND_S``, nothing was lost on the bus, and
  every published sample is in the database within ``DRAIN_TIMEOUT_S`` of the publisher's end;
- ``cpu_cores``: CPU seconds per wall second over the window: the backend side (this process: recorder
  thread, bus drain thread, Zenoh threads), the recorder and bus threads alone, the router, the
  publisher, and PostgreSQL's backends serving the database;
- ``chunk_write_ms``: duration of each chunk write of the recorder (``Recorder._write``: the session row,
  packing the chunk — ``codec_baseline.encode_chunk_ms_per_chunk`` of it — and its min/max envelope —
  ``codec_baseline.envelope_ms_per_chunk`` —, the inserts, the session update, commit) p50 / p99 / max;
- ``vs_codec_baseline``: the backend side's CPU over the baseline measured in the same run: decoding the
  same messages and packing them into chunks with their envelopes (``pack_batches``, ``encode_block``,
  ``envelope_of``, ``encode_envelope``) without bus or database.

Then ``flat_out``: ``GOAL_SESSIONS`` sessions' messages decoded and handed to the Recorder's inbox as fast
as it takes them (no bus, no pacing): the sustained rate as a multiple of real time, i.e. how many such
sessions the recorder alone could take on this machine at that moment.

``python -m benchmarks --only recorder_load [--quick]``.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from benchmarks import clinic
from controllers.runtime.session import TELEMETRY_RATE_HZ

RATE_HZ = 1000.0
BATCH_SAMPLES = int(round(RATE_HZ / TELEMETRY_RATE_HZ))  # 20, as the runtime batches at 1 kHz
CONTROLLER = "stiffness_mapping"
SESSIONS = (1, 5, 10, 20, 30)
GOAL_SESSIONS = 20
BACKLOG_BOUND_S = 3.0
DRAIN_TIMEOUT_S = 20.0
SETTLE_S = 2.0  # the first seconds of the window are not used for the rates (chunks fill for 1 s)
SAMPLE_EVERY_S = 0.2
SIGNAL_PERIOD = 5000  # samples of signal generated per session, played in a loop (divisible by BATCH_SAMPLES)
# counters shared with the publisher (a memory-mapped file): state, samples and batches published, and the
# CLOCK_MONOTONIC ns at which its schedule starts (one clock for both processes)
STATE, SAMPLES, BATCHES, START_NS = 0, 1, 2, 3
CONNECTING, PUBLISHING, DONE = 0, 1, 2


def _section(message: str) -> None:
    clinic.progress("recorder_load", message)


def _phase_offsets(n: int) -> np.ndarray:
    """Each session's start within one chunk period (runtimes start at any time: their chunks fall due
    spread over the second, not all at once)."""
    from backend.recorder.recorder import CHUNK_BATCHES

    return np.arange(n) / n * (CHUNK_BATCHES * BATCH_SAMPLES / RATE_HZ)


# --- the publisher process (python -m benchmarks.recorder_load publish …) ------------------------------

def _publish_role(connect: str, session_ids: list[str], seconds: float, controller: str, counters: str,
                  out: str) -> int:
    from devices.protocol import TelemetryBatch, encode, keys
    from devices.protocol.bus import open_session
    from devices.protocol.columns import column_names

    shared = np.memmap(counters, dtype=np.int64, mode="r+", shape=(4,))
    names = column_names(controller)
    n = len(session_ids)
    t_period = np.arange(SIGNAL_PERIOD) / RATE_HZ
    blocks = [np.array([v for v in clinic.signals(names, t_period, seed=i).values()]) for i in range(n)]
    session = open_session("client", connect=connect)
    publishers = [session.declare_publisher(keys.session_telemetry(sid)) for sid in session_ids]
    deadline = time.monotonic() + 30.0
    while not all(p.matching_status.matching for p in publishers):
        if time.monotonic() > deadline:
            print("no subscriber matched the telemetry keys", file=sys.stderr)
            return 1
        time.sleep(0.05)
    batch_period = BATCH_SAMPLES / RATE_HZ
    per_session = int(round(seconds / batch_period))
    k_all, i_all = np.divmod(np.arange(per_session * n), n)
    offsets = _phase_offsets(n)
    dues = k_all * batch_period + offsets[i_all]
    order = np.argsort(dues, kind="stable")
    total = order.size
    late = np.zeros(total)
    cpu0 = time.process_time()
    start_ns = time.monotonic_ns()
    start = start_ns / 1e9
    shared[START_NS] = start_ns
    shared[STATE] = PUBLISHING
    for j, m in enumerate(order):
        k, i = int(k_all[m]), int(i_all[m])
        due = start + dues[m]
        now = time.monotonic()
        if due > now:
            time.sleep(due - now)
            now = time.monotonic()
        late[j] = now - due
        a = (k * BATCH_SAMPLES) % SIGNAL_PERIOD
        block = blocks[i][:, a:a + BATCH_SAMPLES]
        batch = TelemetryBatch(session_id=session_ids[i], seq=k,
                               t=((k * BATCH_SAMPLES + np.arange(BATCH_SAMPLES)) / RATE_HZ).tolist(),
                               series={name: block[c].tolist() for c, name in enumerate(names)})
        publishers[i].put(encode(batch))
        shared[SAMPLES] += BATCH_SAMPLES
        shared[BATCHES] += 1
    wall = time.monotonic() - start
    cpu = time.process_time() - cpu0
    shared[STATE] = DONE
    shared.flush()
    Path(out).write_text(json.dumps({
        "batches": total, "samples": total * BATCH_SAMPLES, "window_s": wall, "cpu_cores": cpu / wall,
        "lateness_p99_ms": float(np.percentile(late, 99)) * 1e3, "lateness_max_ms": float(late.max()) * 1e3,
        "payload_bytes": len(encode(batch))}))
    time.sleep(0.5)
    for p in publishers:
        p.undeclare()
    session.close()
    return 0


# --- the backend side ---------------------------------------------------------------------------------

def _measured_recorder(sessionmaker):
    """The real Recorder, with each chunk transaction timed and the committed samples counted."""
    from backend.recorder.recorder import Recorder

    class MeasuredRecorder(Recorder):
        def __init__(self, sessions):
            super().__init__(sessions)
            self.write_s: list[float] = []
            self.commits: list[tuple[float, int, int]] = []  # (monotonic time, session, last batch seq)
            self.committed = 0

        def _write(self, pk, pending):
            n = sum(len(b.t) for b in pending.batches)
            last = max((b.seq for b in pending.batches), default=-1)
            t0 = time.perf_counter()
            super()._write(pk, pending)
            self.write_s.append(time.perf_counter() - t0)
            self.commits.append((time.monotonic(), pk, last))
            self.committed += n

    return MeasuredRecorder(sessionmaker)


def _codec_baseline(controller: str, session_seconds: int = 20) -> dict:
    """CPU of decoding one session-second of bus messages (50 batches) and packing it into a chunk with its
    envelope, as the recorder does, alone."""
    from backend.recorder.chunks import encode_block, encode_envelope, envelope_of, pack_batches
    from devices.protocol import TelemetryBatch, decode, encode, keys
    from devices.protocol.columns import column_names

    names = column_names(controller)
    t = np.arange(SIGNAL_PERIOD) / RATE_HZ
    data = np.array(list(clinic.signals(names, t).values()))
    key = keys.session_telemetry("1")
    per_chunk = int(TELEMETRY_RATE_HZ)
    payloads = []
    for k in range(per_chunk * session_seconds):
        a = (k * BATCH_SAMPLES) % SIGNAL_PERIOD
        payloads.append(encode(TelemetryBatch(
            session_id="1", seq=k, t=((k * BATCH_SAMPLES + np.arange(BATCH_SAMPLES)) / RATE_HZ).tolist(),
            series={name: data[c, a:a + BATCH_SAMPLES].tolist() for c, name in enumerate(names)})))
    decode_s = encode_s = envelope_s = 0.0
    for i in range(0, len(payloads), per_chunk):
        c0 = time.process_time()
        batches = [decode(key, p) for p in payloads[i:i + per_chunk]]
        c1 = time.process_time()
        t, block = pack_batches(batches, names)
        encode_block(t, block)
        c2 = time.process_time()
        encode_envelope(envelope_of(t, block))
        c3 = time.process_time()
        decode_s, encode_s, envelope_s = decode_s + c1 - c0, encode_s + c2 - c1, envelope_s + c3 - c2
    return {"what": "decode one session-second of telemetry messages and pack it into a chunk with its envelope, "
                    "no bus, no database",
            "cpu_ms_per_session_second": round((decode_s + encode_s + envelope_s) / session_seconds * 1e3, 3),
            "decode_ms_per_session_second": round(decode_s / session_seconds * 1e3, 3),
            "encode_chunk_ms_per_chunk": round(encode_s / session_seconds * 1e3, 3),
            "envelope_ms_per_chunk": round(envelope_s / session_seconds * 1e3, 3), "payload_bytes": len(payloads[0])}


def _flat_out(sessionmaker, controller: str, n: int, seconds: float) -> dict:
    """The backend side as fast as it goes, without the bus: ``n`` sessions' messages (``seconds`` of each,
    in publication order) decoded and handed to the real Recorder's inbox at once; the sustained rate as a
    multiple of real time."""
    from devices.protocol import TelemetryBatch, decode, encode, keys
    from devices.protocol.columns import column_names

    names = column_names(controller)
    pks = clinic.new_sessions(sessionmaker, n, controller, device_id=f"bench-flat-out-{n}")
    t_period = np.arange(SIGNAL_PERIOD) / RATE_HZ
    blocks = [np.array(list(clinic.signals(names, t_period, seed=i).values())) for i in range(n)]
    batch_period = BATCH_SAMPLES / RATE_HZ
    per_session = int(round(seconds / batch_period))
    k_all, i_all = np.divmod(np.arange(per_session * n), n)
    order = np.argsort(k_all * batch_period + _phase_offsets(n)[i_all], kind="stable")
    messages = []
    for m in order:
        k, i = int(k_all[m]), int(i_all[m])
        a = (k * BATCH_SAMPLES) % SIGNAL_PERIOD
        key = keys.session_telemetry(str(pks[i]))
        messages.append((key, encode(TelemetryBatch(
            session_id=str(pks[i]), seq=k, t=((k * BATCH_SAMPLES + np.arange(BATCH_SAMPLES)) / RATE_HZ).tolist(),
            series={name: blocks[i][c, a:a + BATCH_SAMPLES].tolist() for c, name in enumerate(names)}))))
    recorder = _measured_recorder(sessionmaker)
    recorder.start()
    cpu0, t0 = time.process_time(), time.perf_counter()
    for key, payload in messages:
        recorder.submit_batch(decode(key, payload))
    idle = recorder.wait_idle(timeout=600.0)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    recorder.close()
    factor = seconds / wall
    return {"what": "decode + Recorder inbox as fast as possible (no bus), into the same database",
            "sessions": n, "seconds_of_data": seconds, "samples": len(messages) * BATCH_SAMPLES,
            "wall_s": round(wall, 3), "all_written": bool(idle and recorder.committed == len(messages) * BATCH_SAMPLES),
            "realtime_factor": round(factor, 2), "sessions_at_real_time": round(n * factor, 1),
            "samples_per_s": round(len(messages) * BATCH_SAMPLES / wall, 1), "cpu_cores": round(cpu / wall, 3),
            "chunk_write_ms": clinic.percentiles_ms(recorder.write_s)}


def _postgres_backends(url: str) -> list[int]:
    import psycopg

    with psycopg.connect(url, autocommit=True) as conn:
        rows = conn.execute("SELECT pid FROM pg_stat_activity WHERE datname = current_database() "
                            "AND pid <> pg_backend_pid()").fetchall()
    return [r[0] for r in rows]


def _slope(times: np.ndarray, values: np.ndarray) -> float:
    if times.size < 2 or np.ptp(times) <= 0:
        return float("nan")
    return float(np.polyfit(times, values, 1)[0])


def _step(url: str, sessionmaker, endpoint: str, router_pid: int, n: int, seconds: float, controller: str,
          tmp: Path, baseline_cpu_s: float) -> dict:
    import os

    from sqlalchemy import func, select

    from backend.bus.bridge import BusBridge
    from backend.db.models import TelemetryChunk, TherapySession
    from devices.protocol import keys

    pks = clinic.new_sessions(sessionmaker, n, controller, device_id=f"bench-load-{n}")
    recorder = _measured_recorder(sessionmaker)
    recorder.start()
    received = [0]

    def sink(batch) -> None:
        received[0] += len(batch.t)
        recorder.submit_batch(batch)

    bridge = BusBridge("", endpoint, "client", on_telemetry=sink)
    bus_thread = [t for t in threading.enumerate() if t.name == f"bus {keys.ALL_SESSION_TELEMETRY}"][-1]
    counters_path = tmp / f"counters-{n}"
    shared = np.memmap(counters_path, dtype=np.int64, mode="w+", shape=(4,))
    stats_path = tmp / f"publisher-{n}.json"
    log_path = tmp / f"publisher-{n}.log"
    with open(log_path, "wb") as log:
        publisher = subprocess.Popen(
            [sys.executable, "-m", "benchmarks.recorder_load", "publish", "--connect", endpoint,
             "--sessions", ",".join(map(str, pks)), "--seconds", str(seconds), "--controller", controller,
             "--counters", str(counters_path), "--out", str(stats_path)],
            cwd=clinic.REPO, stdout=log, stderr=subprocess.STDOUT)
    me = os.getpid()
    threads = {"recorder_thread": recorder._thread.native_id, "bus_thread": bus_thread.native_id}
    samples: list[tuple[float, int, int, int, int]] = []  # (t, published, received, committed, inbox)

    def cpu_now() -> dict:
        readings = {"backend_process": clinic.cpu_seconds(me), "router": clinic.cpu_seconds(router_pid),
                    "publisher": clinic.cpu_seconds(publisher.pid)}
        readings.update({name: clinic.cpu_seconds(me, tid) for name, tid in threads.items()})
        readings["postgres_backends"] = sum(clinic.cpu_seconds(pid) or 0.0 for pid in pg_pids)
        return readings

    try:
        deadline = time.monotonic() + 60.0
        while shared[STATE] == CONNECTING:
            if publisher.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the publisher did not start:\n{log_path.read_text(errors='replace')}")
            time.sleep(0.01)
        pg_pids = _postgres_backends(url)
        t_start, cpu0 = time.monotonic(), cpu_now()
        while shared[STATE] == PUBLISHING:
            samples.append((time.monotonic(), int(shared[SAMPLES]), received[0], recorder.committed,
                            recorder.inbox.qsize()))
            if publisher.poll() is not None and shared[STATE] != DONE:
                raise RuntimeError(f"the publisher failed:\n{log_path.read_text(errors='replace')}")
            time.sleep(SAMPLE_EVERY_S)
        t_end, cpu1 = time.monotonic(), cpu_now()
        load = clinic.machine_load()
        window = t_end - t_start
        published = int(shared[SAMPLES])
        while recorder.committed < published and time.monotonic() - t_end < DRAIN_TIMEOUT_S:
            time.sleep(0.02)
        drained = recorder.committed >= published
        drain_s = time.monotonic() - t_end
        publisher.wait(30)
        pub = json.loads(stats_path.read_text())
    finally:
        if publisher.poll() is None:
            publisher.send_signal(signal.SIGTERM)
            publisher.wait(10)
        bridge.close()
        recorder.wait_idle(timeout=120.0)
        recorder.close()
    with sessionmaker() as db:
        stored = db.scalar(select(func.sum(TherapySession.sample_count)).where(TherapySession.id.in_(pks))) or 0
        chunks = db.scalar(select(func.count()).select_from(TelemetryChunk).where(TelemetryChunk.session_id.in_(pks)))

    # the age of each chunk when committed: commit time - when its last batch was due at the publisher
    start = int(shared[START_NS]) / 1e9
    index = {pk: i for i, pk in enumerate(pks)}
    batch_period = BATCH_SAMPLES / RATE_HZ
    offsets = _phase_offsets(n)
    commits = np.array([(c_t - start, c_t - (start + seq * batch_period + offsets[index[pk]]))
                        for c_t, pk, seq in recorder.commits if pk in index and seq >= 0], dtype=float)
    live = commits[commits[:, 0] <= window + drain_s] if commits.size else commits.reshape(0, 2)
    steady = (live[:, 0] >= SETTLE_S) & (live[:, 0] <= seconds)  # every session publishing
    age_steady = live[steady, 1]
    arr = np.array(samples, dtype=float)
    times = arr[:, 0] - t_start
    use = (times >= SETTLE_S) & (times <= seconds)
    offered = _slope(times[use], arr[use, 1])
    ingested = _slope(times[use], arr[use, 3])
    backlog_s = (arr[:, 1] - arr[:, 3]) / (n * RATE_HZ)
    wall_cpu = {name: clinic.cores(cpu0[name], cpu1[name], window) for name in cpu0}
    python_cores = (wall_cpu["recorder_thread"] or 0.0) + (wall_cpu["bus_thread"] or 0.0)
    lost = published - received[0]
    result = {
        "sessions": n, "window_s": round(window, 2), "machine_load": load, "nominal_samples_per_s": n * RATE_HZ,
        "offered_samples_per_s": round(offered, 1), "ingested_samples_per_s": round(ingested, 1),
        "ingest_vs_offered": round(ingested / offered, 4) if offered > 0 else None,
        "samples_published": published, "samples_received_by_backend": received[0],
        "samples_committed": recorder.committed, "samples_in_database": int(stored), "chunks_in_database": chunks,
        "lost_on_bus_samples": lost,
        "backlog_s": {"max_steady": round(float(backlog_s[use].max()), 3),
                      "at_end": round(float(backlog_s[-1]), 3),
                      "growth_s_per_s": round(_slope(times[use], backlog_s[use]), 4),
                      "bound": BACKLOG_BOUND_S},
        "chunk_age_at_commit_s": {
            "p50": round(float(np.percentile(age_steady, 50)), 3) if age_steady.size else None,
            "p99": round(float(np.percentile(age_steady, 99)), 3) if age_steady.size else None,
            "max": round(float(age_steady.max()), 3) if age_steady.size else None,
            "growth_s_per_s": round(_slope(live[steady, 0], age_steady), 4) if age_steady.size > 2 else None,
            "max_after_publishing": round(float(live[live[:, 0] > seconds, 1].max()), 3)
            if (live[:, 0] > seconds).any() else None,
            "bound": BACKLOG_BOUND_S},
        "recorder_inbox_max_batches": int(arr[:, 4].max()),
        "drain_s": round(drain_s, 3), "drained": drained,
        "cpu_cores": wall_cpu,
        "sessions_per_python_core": round(n / python_cores, 1) if python_cores > 0 else None,
        "chunk_write_ms": clinic.percentiles_ms(recorder.write_s),
        "publisher": {"lateness_p99_ms": round(pub["lateness_p99_ms"], 3),
                      "lateness_max_ms": round(pub["lateness_max_ms"], 3), "payload_bytes": pub["payload_bytes"]},
        "vs_codec_baseline": (round(wall_cpu["backend_process"] / (n * baseline_cpu_s), 2)
                              if wall_cpu["backend_process"] and baseline_cpu_s > 0 else None),
    }
    age = result["chunk_age_at_commit_s"]
    result["keeps_up"] = bool(
        age_steady.size and age["max"] <= BACKLOG_BOUND_S and result["backlog_s"]["max_steady"] <= BACKLOG_BOUND_S
        and lost == 0 and drained and int(stored) == published)
    return result


def run(sessions: tuple[int, ...] = SESSIONS, seconds: float = 30.0, controller: str = CONTROLLER,
        database_url: str | None = None, flat_out_sessions: int = GOAL_SESSIONS, flat_out_s: float = 15.0) -> dict:
    """Each N of ``sessions`` for ``seconds`` of real time, then ``flat_out_sessions`` sessions of
    ``flat_out_s`` seconds as fast as possible, into a fresh PostgreSQL database (or ``database_url``,
    already migrated)."""
    from backend.db import create_db_engine, create_session_factory
    from backend.db.migrate import upgrade_head
    from benchmarks.runtime_timing import _wait_listening
    from devices.protocol.columns import column_names

    began = time.monotonic()
    created = None
    if database_url is None:
        created = database_url = clinic.postgres_database()
        if database_url is None:
            return {"skipped": "PostgreSQL did not answer"}
        upgrade_head(database_url)
    port = clinic.free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    baseline = _codec_baseline(controller)
    results: dict = {
        "database": database_url.split(":")[0], "controller": controller, "columns": len(column_names(controller)),
        "rate_hz": RATE_HZ, "batch_samples": BATCH_SAMPLES, "batches_per_s_per_session": TELEMETRY_RATE_HZ,
        "step_s": seconds, "path": "publisher process -> Zenoh router process -> BusBridge -> Recorder -> PostgreSQL",
        "goal": f"{GOAL_SESSIONS} sessions, ingest keeping up", "codec_baseline": baseline}
    engine = create_db_engine(database_url)
    sessionmaker = create_session_factory(engine)
    with tempfile.TemporaryDirectory(prefix="rehab-recorder-load-") as tmp_name:
        tmp = Path(tmp_name)
        router_log = open(tmp / "router.log", "wb")
        router = subprocess.Popen([sys.executable, "-m", "devices.protocol.router", "--listen", endpoint],
                                  cwd=clinic.REPO, stdout=router_log, stderr=subprocess.STDOUT)
        try:
            _wait_listening(port)
            for n in sessions:
                _section(f"{n} session(s) of {controller} at {RATE_HZ:g} Hz through the router for {seconds:g} s…")
                r = _step(database_url, sessionmaker, endpoint, router.pid, n, seconds, controller, tmp,
                          baseline["cpu_ms_per_session_second"] / 1e3)
                results[f"{n}_sessions"] = r
                _section(f"  offered {r['offered_samples_per_s']:.0f}/s, ingested {r['ingested_samples_per_s']:.0f}/s, "
                         f"backlog max {r['backlog_s']['max_steady']:.2f} s, chunk age max {r['chunk_age_at_commit_s']['max']} s, keeps up {r['keeps_up']}, "
                         f"cpu {r['cpu_cores']}, write {r['chunk_write_ms']}")
            _section(f"{flat_out_sessions} sessions × {flat_out_s:g} s as fast as possible, without the bus…")
            flat = results["flat_out"] = _flat_out(sessionmaker, controller, flat_out_sessions, flat_out_s)
            _section(f"  {flat['realtime_factor']:g} × real time ({flat['sessions_at_real_time']:g} sessions' worth), "
                     f"cpu {flat['cpu_cores']}")
        finally:
            router.send_signal(signal.SIGTERM)
            try:
                router.wait(10)
            except subprocess.TimeoutExpired:
                router.kill()
                router.wait()
            router_log.close()
            engine.dispose()
            if created:
                clinic.drop_database(created)
    kept = [n for n in sessions if results[f"{n}_sessions"]["keeps_up"]]
    results["most_sessions_kept_up"] = max(kept) if kept else 0
    results["duration_s"] = round(time.monotonic() - began, 1)
    if GOAL_SESSIONS in sessions:
        results["meets_goal"] = results[f"{GOAL_SESSIONS}_sessions"]["keeps_up"]
    return results


def main(argv: list[str] | None = None) -> int:
    """The publisher role (started by ``run``)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m benchmarks.recorder_load")
    parser.add_argument("role", choices=("publish",))
    parser.add_argument("--connect", required=True)
    parser.add_argument("--sessions", required=True, help="comma-separated session ids")
    parser.add_argument("--seconds", type=float, required=True)
    parser.add_argument("--controller", default=CONTROLLER)
    parser.add_argument("--counters", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    return _publish_role(args.connect, args.sessions.split(","), args.seconds, args.controller, args.counters,
                         args.out)


if __name__ == "__main__":
    raise SystemExit(main())
