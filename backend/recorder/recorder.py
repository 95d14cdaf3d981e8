"""The recorder: every telemetry batch and session event into the database, nothing lost, nothing twice.

Zenoh callbacks hand batches and events to ``submit_*``; one writer thread groups each session's
batches into chunks of about a second (``CHUNK_BATCHES``) and inserts them, each with its min/max envelope
(``backend.recorder.chunks``) for zoomed-out plots. Chunks are idempotent on
(session, seq): a batch already stored (re-sent, or fetched again from the runtime's spool) is skipped.
Gaps are filled from the runtime's spool (telemetry and events): when a session ends, when a batch
arrives whose seq jumps past the last one seen (a backend restarted mid-session, or a bus outage), and at
start-up for every session the database still calls live (``submit_reconcile``): a session the runtime no
longer runs is then closed with the end its spool recorded, or marked interrupted with the reason.

``interrupted`` is the status of a session whose runtime died under it (its process, or the bus): the data
recorded so far is kept, and if the runtime's spool later tells how the session ended, that end replaces it.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable

import numpy as np
from dataclasses import dataclass, field

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from backend.db.base import utcnow
from backend.db.models import SessionEvent as EventRow
from backend.db.models import TelemetryChunk, TelemetryEnvelope, TherapySession
from backend.recorder.chunks import encode_block, encode_envelope, envelope_of, pack_batches
from backend.sessions import telemetry
from controllers.simulate.summary import summarise
from devices.protocol import RuntimeStatus, SessionEvent, SpoolReply, TelemetryBatch
from devices.protocol.columns import mode_name

log = logging.getLogger(__name__)

CHUNK_BATCHES = 50  # ~1 s at 50 batches/s
FLUSH_AFTER_S = 1.0  # a partial chunk is written once its oldest batch waited this long
END_KINDS = {"stopped": "stopped", "faulted": "faulted"}
STATUS_KINDS = {"paused": "paused", "resumed": "running"}  # a live session's status follows these events
LIVE = ("running", "paused")


@dataclass
class _Pending:
    batches: list[TelemetryBatch] = field(default_factory=list)
    since: float = 0.0
    stored: set[int] | None = None  # batch seqs already in the database (loaded on first use)


class Recorder:
    def __init__(self, sessions: sessionmaker[Session],
                 fetch_spool: Callable[..., SpoolReply | None] | None = None,
                 on_session_ended: Callable[[str, str], None] | None = None,
                 runtime_status: Callable[[str], RuntimeStatus | None] | None = None):
        self.sessions = sessions
        self.fetch_spool = fetch_spool  # (bus session id, from_seq, from_event_seq) -> SpoolReply | None
        self.runtime_status = runtime_status  # device id -> its runtime's status, None when it does not answer
        self.last_seen: dict[int, int] = {}  # newest batch seq seen live per session (gap detection)
        self._catching_up = False
        self.on_session_ended = on_session_ended  # (bus session id, "stopped" | "faulted" | "interrupted")
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.pending: dict[int, _Pending] = {}
        self.dropped_unknown_session = 0
        self._stop = threading.Event()
        self._idle = threading.Event()
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._flush_all()

    def submit_batch(self, batch: TelemetryBatch) -> None:
        self._idle.clear()
        self.inbox.put(batch)

    def submit_event(self, event: SessionEvent) -> None:
        self._idle.clear()
        self.inbox.put(event)

    def submit_runtime_lost(self, device_id: str) -> None:
        """The device's runtime left the bus: its live sessions fault (their recorded data stays)."""
        self._idle.clear()
        self.inbox.put(("runtime_lost", device_id))

    def submit_runtime_found(self, device_id: str) -> None:
        """A device's runtime joined the bus: its latest session's spool may hold what was not received."""
        self._idle.clear()
        self.inbox.put(("runtime_found", device_id))

    def submit_reconcile(self) -> None:
        """Check every session the database calls live against its runtime (call once the bus is up)."""
        self._idle.clear()
        self.inbox.put(("reconcile", ""))

    def wait_idle(self, timeout: float = 5.0) -> bool:
        """Block until everything submitted so far is written (tests, shutdown)."""
        self.inbox.put(None)
        return self._idle.wait(timeout)

    # --- writer thread -----------------------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                item = self.inbox.get(timeout=0.2)
            except queue.Empty:
                item = False
            try:
                if isinstance(item, TelemetryBatch):
                    self._add(item)
                elif isinstance(item, SessionEvent):
                    self._store_event(item)
                elif isinstance(item, tuple) and item[0] == "reconcile":
                    self._reconcile()
                elif isinstance(item, tuple) and item[0] == "runtime_found":
                    self._runtime_found(item[1])
                elif isinstance(item, tuple):
                    self._runtime_lost(item[1])
                self._flush_due(force=item is None)
            except Exception:
                log.exception("recorder error (will retry on the next batch)")
            if item is None:
                self._idle.set()

    def _session_pk(self, bus_id: str) -> int | None:
        try:
            return int(bus_id)
        except ValueError:
            self.dropped_unknown_session += 1
            return None

    def _add(self, batch: TelemetryBatch) -> None:
        pk = self._session_pk(batch.session_id)
        if pk is None:
            return
        pending = self.pending.setdefault(pk, _Pending())
        previous = self.last_seen.get(pk)
        self.last_seen[pk] = batch.seq if previous is None else max(previous, batch.seq)
        if batch.seq > (previous if previous is not None else -1) + 1:  # a jump: fill what came before
            self._catch_up(pk, upto=batch.seq)
        if not pending.batches:
            pending.since = time.monotonic()
        pending.batches.append(batch)
        if len(pending.batches) >= CHUNK_BATCHES:
            self._write(pk, pending)

    def _flush_due(self, force: bool = False) -> None:
        now = time.monotonic()
        for pk, pending in list(self.pending.items()):
            if pending.batches and (force or now - pending.since >= FLUSH_AFTER_S):
                self._write(pk, pending)

    def _flush_all(self) -> None:
        for pk, pending in list(self.pending.items()):
            if pending.batches:
                self._write(pk, pending)

    def _write(self, pk: int, pending: _Pending) -> None:
        batches, pending.batches = pending.batches, []
        with self.sessions() as db:
            if db.get(TherapySession, pk) is None:
                self.dropped_unknown_session += 1
                return
            if pending.stored is None:
                pending.stored = _stored_seqs(db, pk)
            fresh: dict[int, TelemetryBatch] = {}
            for batch in batches:
                if batch.seq not in pending.stored:
                    fresh[batch.seq] = batch
            if fresh:
                self._insert_runs(db, pk, [fresh[s] for s in sorted(fresh)])
                pending.stored.update(fresh)
            db.commit()

    def _insert_runs(self, db: Session, pk: int, batches: list[TelemetryBatch]) -> None:
        """Insert consecutive runs of batches as chunks (a chunk never spans a gap in seq)."""
        run: list[TelemetryBatch] = []
        for batch in batches:
            if run and batch.seq != run[-1].seq + 1:
                self._insert_chunk(db, pk, run)
                run = []
            run.append(batch)
        if run:
            self._insert_chunk(db, pk, run)

    def _insert_chunk(self, db: Session, pk: int, run: list[TelemetryBatch]) -> None:
        columns = list(run[0].series)
        t, block = pack_batches(run, columns)
        if t.size == 0:
            return
        # The recorder is the only writer of chunks and checks the stored seqs first; the unique
        # (session, seq) constraint backs that up.
        db.add(TelemetryChunk(session_id=pk, seq=run[0].seq, last_seq=run[-1].seq, t0=float(t[0]),
                              t1=float(t[-1]), n_samples=int(t.size), columns=columns, data=encode_block(t, block),
                              envelope=TelemetryEnvelope(data=encode_envelope(envelope_of(t, block)))))
        session = db.get(TherapySession, pk)
        session.sample_count = (session.sample_count or 0) + int(t.size)
        session.last_seq = max(session.last_seq, run[-1].seq)

    def _store_event(self, event: SessionEvent, caught_up: bool = False) -> None:
        pk = self._session_pk(event.session_id)
        if pk is None:
            return
        end_state = END_KINDS.get(event.kind)
        if end_state:  # the session's last batches must be in before it is marked ended
            pending = self.pending.get(pk)
            if pending and pending.batches:
                self._write(pk, pending)
            last_seq = int(event.data.get("last_seq", -1))
            if last_seq >= 0 and not caught_up:
                self._catch_up(pk, upto=last_seq + 1)
        with self.sessions() as db:
            session = db.get(TherapySession, pk)
            if session is None:
                self.dropped_unknown_session += 1
                return
            exists = db.scalar(select(EventRow.id).where(EventRow.session_id == pk, EventRow.seq == event.seq))
            if exists is None:
                db.add(EventRow(session_id=pk, seq=event.seq, t=event.t if math.isfinite(event.t) else None,
                                wall_time=event.wall_time,
                                kind=event.kind, message=event.message, data=dict(event.data)))
            if event.kind in STATUS_KINDS and session.status in LIVE:
                session.status = STATUS_KINDS[event.kind]
            if end_state and session.status not in ("stopped", "faulted"):  # the spool's end replaces "interrupted"
                session.status = end_state
                session.stopped_at = utcnow()
                if end_state == "faulted":
                    session.fault_reason = event.message
            db.commit()
        if end_state:
            self._summarise(pk)
        if end_state and self.on_session_ended:
            self.on_session_ended(event.session_id, end_state)

    def _runtime_lost(self, device_id: str) -> None:
        with self.sessions() as db:
            live = db.scalars(select(TherapySession).where(TherapySession.device_id == device_id,
                                                           TherapySession.status.in_(("running", "paused")))).all()
            for session in live:
                pending = self.pending.get(session.id)
                if pending and pending.batches:
                    self._write(session.id, pending)
                session.status, session.stopped_at = "interrupted", utcnow()
                session.fault_reason = (f"the control runtime of device {device_id} left the bus (its process "
                                        f"stopped, or the bus went down); the device went into its protective "
                                        f"stop. The data recorded until then is kept")
            db.commit()
            ended = [str(s.id) for s in live]
        for bus_id in ended:
            self._summarise(int(bus_id))
        for bus_id in ended:
            log.warning("session %s interrupted: runtime of %s lost", bus_id, device_id)
            if self.on_session_ended:
                self.on_session_ended(bus_id, "interrupted")

    def _catch_up(self, pk: int, upto: int | None) -> bool:
        """Fetch from the runtime's spool the batches below ``upto`` (every one when None) and the events
        this database lacks; False when the spool did not answer."""
        if self.fetch_spool is None or self._catching_up:
            return False
        self._catching_up = True
        try:
            with self.sessions() as db:
                stored = _stored_seqs(db, pk)
                stored_events = set(db.scalars(select(EventRow.seq).where(EventRow.session_id == pk)))
            pending = self.pending.get(pk)
            stored.update(b.seq for b in (pending.batches if pending else ()))
            from_seq = next(seq for seq in range(len(stored) + 1) if seq not in stored)
            first_event = next(seq for seq in range(len(stored_events) + 1) if seq not in stored_events)
            reply = self.fetch_spool(str(pk), from_seq, first_event)
            if reply is None or reply.error:
                log.warning("session %s: the runtime's spool did not answer (%s)", pk,
                            reply.error if reply else "no reply")
                return False
            events = [e for e in reply.events if e.seq not in stored_events]
            ended = any(e.kind in END_KINDS for e in events)  # then the spool holds the whole session
            limit = reply.last_seq if upto is None or ended else min(upto - 1, reply.last_seq)
            fetched = 0
            while reply is not None and reply.batches and from_seq <= limit:
                fresh = [b for b in reply.batches if b.seq not in stored and b.seq <= limit]
                if fresh:
                    self._write(pk, _Pending(batches=fresh))
                    stored.update(b.seq for b in fresh)
                    fetched += len(fresh)
                from_seq = reply.batches[-1].seq + 1
                reply = self.fetch_spool(str(pk), from_seq) if from_seq <= limit else None
            if pending is not None:
                pending.stored = None  # reload: the spool's batches are stored now
            if fetched:
                log.info("session %s: %d batches filled from the runtime's spool", pk, fetched)
        finally:
            self._catching_up = False
        for event in events:
            self._store_event(event, caught_up=True)
        return True

    def _summarise(self, pk: int) -> None:
        """The session's summary from everything recorded (again when a spool fills it in later)."""
        with self.sessions() as db:
            session = db.get(TherapySession, pk)
            if session is None:
                return
            t, series = telemetry.load(db, pk)
            codes = series.get("mode", np.full(t.size, np.nan))
            modes = [mode_name(c) for c in codes]
            rate = (1.0 / float(np.median(np.diff(t)))) if t.size > 1 else 1.0
            session.summary = _jsonable(summarise(series, modes, t.size / rate))
            db.commit()

    def _runtime_found(self, device_id: str) -> None:
        with self.sessions() as db:
            latest = db.scalar(select(TherapySession.id).where(TherapySession.device_id == device_id,
                                                               TherapySession.started_at.is_not(None))
                               .order_by(TherapySession.id.desc()).limit(1))
        if latest is not None and self._catch_up(latest, upto=None):
            with self.sessions() as db:
                ended = db.get(TherapySession, latest).status not in LIVE
            if ended:
                self._summarise(latest)  # with what the spool filled in

    def _reconcile(self) -> None:
        with self.sessions() as db:
            live = [(s.id, s.device_id) for s in db.scalars(select(TherapySession).where(
                TherapySession.status.in_(LIVE)))]
        for pk, device_id in live:
            self._catch_up(pk, upto=None)
            status = self.runtime_status(device_id) if self.runtime_status else None
            with self.sessions() as db:
                session = db.get(TherapySession, pk)
                if session is None or session.status not in LIVE:
                    continue  # its spool held its end
                if status is not None and status.session_id == str(pk) and status.state in LIVE:
                    session.status = status.state
                    db.commit()
                    continue
                now = "is not on the bus" if status is None else f"is {status.state}"
                session.status, session.stopped_at = "interrupted", utcnow()
                session.fault_reason = (f"the session ended while the backend was away (the runtime of {device_id} "
                                        f"{now}); its recorded data is kept")
                db.commit()
            log.warning("session %s interrupted (found at reconciliation)", pk)
            self._summarise(pk)
            if self.on_session_ended:
                self.on_session_ended(str(pk), "interrupted")


def _stored_seqs(db: Session, pk: int) -> set[int]:
    rows = db.execute(select(TelemetryChunk.seq, TelemetryChunk.last_seq).where(TelemetryChunk.session_id == pk))
    return {seq for first, last in rows for seq in range(first, last + 1)}


def _jsonable(value):
    """NaN → None, numpy scalars → floats: the summary goes into a JSON column."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
