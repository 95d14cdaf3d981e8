from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone

import pytest
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError, StatementError
from sqlalchemy.orm import Session

from backend.db import (
    AuditLog,
    AuditLogIsAppendOnly,
    Patient,
    SessionEvent,
    TelemetryChunk,
    TherapySession,
    User,
    utcnow,
)


def _user(db: Session) -> User:
    user = User(username="u", full_name="U", role="clinician", password_hash="x")
    db.add(user)
    db.flush()
    return user


def _patient(db: Session, code: str = "P-1") -> Patient:
    p = Patient(code=code, full_name="P", height_m=1.7, mass_kg=70, forearm_length_m=0.45, affected_side="left")
    db.add(p)
    db.flush()
    return p


def _session(db: Session) -> TherapySession:
    s = TherapySession(
        patient_id=_patient(db).id, device_id="pvsed-1", controller="aan", created_by_id=_user(db).id
    )
    db.add(s)
    db.flush()
    return s


def test_defaults_and_utc_datetimes_round_trip(db_session: Session) -> None:
    s = _session(db_session)
    s.params = {"k": [1.5, 2.5]}
    s.started_at = datetime(2026, 3, 1, 12, 0, tzinfo=timezone(timedelta(hours=2)))
    db_session.commit()
    db_session.expunge_all()
    loaded = db_session.get(TherapySession, s.id)
    assert loaded is not None
    assert (loaded.status, loaded.sample_count, loaded.last_seq, loaded.fault_reason) == ("starting", 0, -1, "")
    assert loaded.params == {"k": [1.5, 2.5]} and loaded.summary is None and loaded.stopped_at is None
    assert loaded.started_at == datetime(2026, 3, 1, 10, 0, tzinfo=UTC)
    assert loaded.started_at.tzinfo is UTC and loaded.created_at.tzinfo is UTC
    assert abs((utcnow() - loaded.created_at).total_seconds()) < 60
    assert loaded.patient.code == "P-1" and loaded.created_by.username == "u"


def test_naive_datetime_is_refused(db_session: Session) -> None:
    s = _session(db_session)
    s.started_at = datetime(2026, 3, 1, 12, 0)
    with pytest.raises(StatementError, match="naive datetime"):
        db_session.flush()


def test_events_and_chunks_are_unique_per_session_and_seq(db_session: Session) -> None:
    s = _session(db_session)
    db_session.add(SessionEvent(session_id=s.id, seq=0, t=0.0, wall_time=1.7e9, kind="started", data={"a": 1}))
    blob = bytes(range(256)) * 10
    db_session.add(
        TelemetryChunk(session_id=s.id, seq=0, last_seq=49, t0=0.0, t1=0.999, n_samples=1000, columns=["q"], data=blob)
    )
    db_session.commit()
    chunk = db_session.scalar(select(TelemetryChunk))
    assert chunk is not None and chunk.data == blob and chunk.columns == ["q"]
    db_session.add(SessionEvent(session_id=s.id, seq=0, t=0.1, wall_time=1.7e9, kind="paused"))
    with pytest.raises(IntegrityError):
        db_session.commit()
    db_session.rollback()
    db_session.add(
        TelemetryChunk(session_id=s.id, seq=0, last_seq=1, t0=0, t1=1, n_samples=1, columns=[], data=b"")
    )
    with pytest.raises(IntegrityError):
        db_session.commit()


def test_foreign_keys_are_enforced(db_session: Session) -> None:
    db_session.add(TherapySession(patient_id=999, device_id="d", controller="c", created_by_id=999))
    with pytest.raises(IntegrityError):
        db_session.commit()


def test_check_constraints(db_session: Session) -> None:
    db_session.add(User(username="x", role="superuser", password_hash="x"))
    with pytest.raises(IntegrityError):
        db_session.commit()


def test_audit_log_is_append_only(db_session: Session) -> None:
    row = AuditLog(action="x.create", entity="x", entity_id="1", before=None, after={"a": 1})
    db_session.add(row)
    db_session.commit()
    row.action = "x.forged"
    with pytest.raises(AuditLogIsAppendOnly):
        db_session.commit()
    db_session.rollback()
    db_session.delete(row)
    with pytest.raises(AuditLogIsAppendOnly):
        db_session.commit()
