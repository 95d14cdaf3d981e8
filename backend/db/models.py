"""The whole relational schema. Every component imports its tables from here; migrations mirror this file.

Conventions: integer surrogate keys, timezone-aware UTC datetimes (``backend.db.utcnow``), SI units in column
names (``_m``, ``_kg``, ``_rad``, ``t`` in seconds), JSON columns through ``sqlalchemy.JSON`` (so they work on
SQLite and PostgreSQL). JSON values are not change-tracked in place: assign a new dict/list to update one.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Final

from sqlalchemy import (
    CheckConstraint,
    Float,
    ForeignKey,
    Index,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
    event,
)
from sqlalchemy.orm import Mapped, Session, mapped_column, relationship

from backend.db.base import Base, utcnow

ROLES: Final = ("admin", "clinician", "therapist")
SIDES: Final = ("left", "right")
# interrupted: the runtime died under the session (its process or the bus); the data recorded so far is kept
SESSION_STATUSES: Final = ("starting", "running", "paused", "stopped", "faulted", "interrupted")


def _in(column: str, values: tuple[str, ...]) -> str:
    return f"{column} IN ({', '.join(repr(v) for v in values)})"


class User(Base):
    __tablename__ = "users"
    __table_args__ = (CheckConstraint(_in("role", ROLES), name="role"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    full_name: Mapped[str] = mapped_column(String(200), default="")
    role: Mapped[str] = mapped_column(String(16))  # one of ROLES
    password_hash: Mapped[str] = mapped_column(String(255))
    is_active: Mapped[bool] = mapped_column(default=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    # consecutive failed sign-ins; at settings.login_max_failures the account is locked until locked_until
    failed_logins: Mapped[int] = mapped_column(default=0, server_default="0")
    locked_until: Mapped[datetime | None]
    # tokens issued before this (whole seconds) are refused: set when the password changes
    tokens_valid_after: Mapped[datetime | None]

    def __repr__(self) -> str:
        return f"User(id={self.id!r}, username={self.username!r}, role={self.role!r})"


class RevokedToken(Base):
    """An access token signed out before it expired (its ``jti`` claim); rows past ``expires_at`` are purged."""

    __tablename__ = "revoked_tokens"

    jti: Mapped[str] = mapped_column(String(64), primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"))
    expires_at: Mapped[datetime] = mapped_column(index=True)


class Device(Base):
    """A device registered with the clinic: who it is, where it stands. Online state comes from the bus;
    a device is retired, never deleted (sessions refer to its id)."""

    __tablename__ = "devices"

    id: Mapped[int] = mapped_column(primary_key=True)
    device_id: Mapped[str] = mapped_column(String(64), unique=True)  # its id on the bus
    kind: Mapped[str] = mapped_column(String(32))  # pvsed, end_effector, cable_arm
    name: Mapped[str] = mapped_column(String(200), default="")
    location: Mapped[str] = mapped_column(String(200), default="")
    serial_number: Mapped[str] = mapped_column(String(100), default="")
    notes: Mapped[str] = mapped_column(Text, default="")
    retired: Mapped[bool] = mapped_column(default=False)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)


class Patient(Base):
    __tablename__ = "patients"
    __table_args__ = (CheckConstraint(_in("affected_side", SIDES), name="affected_side"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(32), unique=True)  # pseudonymous, e.g. "P-0001"
    full_name: Mapped[str] = mapped_column(String(200))
    birth_year: Mapped[int | None]
    height_m: Mapped[float] = mapped_column(Float)
    mass_kg: Mapped[float] = mapped_column(Float)
    forearm_length_m: Mapped[float] = mapped_column(Float)  # forearm-and-hand length, elbow to fingertip
    affected_side: Mapped[str] = mapped_column(String(8))  # "left" | "right"
    rom_min_rad: Mapped[float | None] = mapped_column(Float)  # range-of-motion limits of the affected joint
    rom_max_rad: Mapped[float | None] = mapped_column(Float)
    notes: Mapped[str] = mapped_column(Text, default="")
    archived: Mapped[bool] = mapped_column(default=False)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)

    def __repr__(self) -> str:
        return f"Patient(id={self.id!r}, code={self.code!r})"


class MvcCalibration(Base):
    """One MVC calibration trial of a patient on a device: per sEMG channel, the value (mV) sessions on that
    device's channels normalise with. ``status``: running → done (``mvc_mV`` set) or failed (``error``)."""

    __tablename__ = "mvc_calibrations"

    id: Mapped[int] = mapped_column(primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id", ondelete="RESTRICT"), index=True)
    device_id: Mapped[str] = mapped_column(String(64))
    channels: Mapped[list[str]] = mapped_column(default=list)
    duration_s: Mapped[float] = mapped_column(Float)
    status: Mapped[str] = mapped_column(String(16), default="running")
    mvc_mV: Mapped[list[float] | None]
    error: Mapped[str] = mapped_column(Text, default="")
    created_by_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="RESTRICT"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None]


class Preset(Base):
    """A patient's saved controller parameters under a name. Its parameters are its versions' (the newest
    is the one a session starts from); a change appends a version, it never edits one."""

    __tablename__ = "presets"
    __table_args__ = (UniqueConstraint("patient_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id", ondelete="RESTRICT"))
    name: Mapped[str] = mapped_column(String(100))
    controller: Mapped[str] = mapped_column(String(64))
    archived: Mapped[bool] = mapped_column(default=False)
    created_by_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="RESTRICT"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    patient: Mapped[Patient] = relationship()
    created_by: Mapped[User] = relationship()
    versions: Mapped[list["PresetVersion"]] = relationship(back_populates="preset",
                                                           order_by="PresetVersion.version")

    @property
    def latest(self) -> "PresetVersion":
        """The newest version (a preset always has one: it is created with version 1)."""
        return self.versions[-1]

    @property
    def label(self) -> str:
        """How messages name it: ``Preset 3 ("Gentle")``."""
        return f'Preset {self.id} ("{self.name}")'

    def __repr__(self) -> str:
        return f"Preset(id={self.id!r}, patient_id={self.patient_id!r}, name={self.name!r})"


class PresetVersion(Base):
    """One version of a preset: its parameters and why they changed. Never changed or deleted (the flush guard
    below refuses it): a change of parameters is a new version."""

    __tablename__ = "preset_versions"
    __table_args__ = (UniqueConstraint("preset_id", "version"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    preset_id: Mapped[int] = mapped_column(ForeignKey("presets.id", ondelete="RESTRICT"))
    version: Mapped[int]  # 1, 2, 3 … per preset
    params: Mapped[dict[str, Any]] = mapped_column(default=dict)
    note: Mapped[str] = mapped_column(Text, default="")
    created_by_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="RESTRICT"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    preset: Mapped[Preset] = relationship(back_populates="versions")
    created_by: Mapped[User] = relationship()


class TherapySession(Base):
    """One therapy session of a patient on a device, run by a controller with parameters."""

    __tablename__ = "sessions"

    id: Mapped[int] = mapped_column(primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id", ondelete="RESTRICT"), index=True)
    device_id: Mapped[str] = mapped_column(String(64), index=True)
    controller: Mapped[str] = mapped_column(String(64))
    params: Mapped[dict[str, Any]] = mapped_column(default=dict)
    status: Mapped[str] = mapped_column(String(16), default="starting")  # one of SESSION_STATUSES
    # local: a therapist at the device; remote: the dashboard only (the backend-loss policy, docs/safety.md)
    supervision: Mapped[str] = mapped_column(String(8), default="remote", server_default="remote")
    task: Mapped[str] = mapped_column(Text, default="", server_default="")  # what the patient is asked to do
    created_by_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="RESTRICT"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None]
    stopped_at: Mapped[datetime | None]
    sample_count: Mapped[int] = mapped_column(default=0)
    last_seq: Mapped[int] = mapped_column(default=-1)  # last telemetry batch seq recorded
    fault_reason: Mapped[str] = mapped_column(Text, default="")
    summary: Mapped[dict[str, Any] | None]
    # the preset version the session started from (its params, overridden by those given at the start)
    preset_version_id: Mapped[int | None] = mapped_column(ForeignKey("preset_versions.id", ondelete="RESTRICT"))

    patient: Mapped[Patient] = relationship()
    created_by: Mapped[User] = relationship()
    preset_version: Mapped[PresetVersion | None] = relationship()

    def __repr__(self) -> str:
        return f"TherapySession(id={self.id!r}, device_id={self.device_id!r}, status={self.status!r})"


class SessionEvent(Base):
    """An event of a session (mode_changed, params_changed, safety_stop, …), idempotent on (session, seq).

    The unique (session_id, seq) constraint is the index for per-session look-ups (session_id leads it).
    """

    __tablename__ = "session_events"
    __table_args__ = (UniqueConstraint("session_id", "seq"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    seq: Mapped[int]
    t: Mapped[float | None] = mapped_column(Float)  # device clock, s; None before the device's first state
    wall_time: Mapped[float] = mapped_column(Float)  # unix time, s
    kind: Mapped[str] = mapped_column(String(32))
    message: Mapped[str] = mapped_column(Text, default="")
    data: Mapped[dict[str, Any]] = mapped_column(default=dict)


class TelemetryChunk(Base):
    """About a second of a session's telemetry: columnar float32, compressed; idempotent on (session, seq)."""

    __tablename__ = "telemetry_chunks"
    __table_args__ = (
        UniqueConstraint("session_id", "seq"),
        Index(None, "session_id", "t0"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    seq: Mapped[int]  # first telemetry batch seq in the chunk
    last_seq: Mapped[int]
    t0: Mapped[float] = mapped_column(Float)  # device time of the first sample, s
    t1: Mapped[float] = mapped_column(Float)  # device time of the last sample, s
    n_samples: Mapped[int]
    columns: Mapped[list[str]]  # series names, in the order of the data's columns
    data: Mapped[bytes] = mapped_column(LargeBinary)
    envelope: Mapped[TelemetryEnvelope | None] = relationship(lazy="raise", passive_deletes=True)


class TelemetryEnvelope(Base):
    """A chunk's min/max envelope (``backend.recorder.chunks``: per ~50 ms sub-bucket, its first and last time
    and each series' minimum and maximum in time order), written with the chunk; a zoomed-out plot reads these
    instead of the samples. A table of its own, so that reading them never touches the chunks' data (SQLite
    keeps a row's columns after a large blob behind its overflow pages). Chunks recorded before migration 0006
    have none: their envelope is computed from their data when read."""

    __tablename__ = "telemetry_envelopes"

    chunk_id: Mapped[int] = mapped_column(ForeignKey("telemetry_chunks.id", ondelete="CASCADE"), primary_key=True)
    data: Mapped[bytes] = mapped_column(LargeBinary)


class AuditLog(Base):
    """Append-only record of every change: who, when, what, before → after, from where. Never updated or
    deleted: no code path does, the flush hook below refuses it, and database triggers (migration 0005) refuse
    UPDATE, DELETE and TRUNCATE from any client."""

    __tablename__ = "audit_log"
    __table_args__ = (Index(None, "entity", "entity_id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[datetime] = mapped_column(default=utcnow, index=True)
    user_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))  # None: the system
    action: Mapped[str] = mapped_column(String(64))  # e.g. "patient.create"
    entity: Mapped[str] = mapped_column(String(64))  # e.g. "patient"
    entity_id: Mapped[str] = mapped_column(String(64))
    before: Mapped[dict[str, Any] | None]
    after: Mapped[dict[str, Any] | None]
    client_address: Mapped[str | None] = mapped_column(String(64))  # the request's client; None: the system

    user: Mapped[User | None] = relationship()


class AuditLogIsAppendOnly(RuntimeError):
    pass


class PresetVersionIsImmutable(RuntimeError):
    pass


@event.listens_for(Session, "before_flush")
def _refuse_audit_changes(session: Session, _context: Any, _instances: Any) -> None:
    for obj in (*session.dirty, *session.deleted):
        if isinstance(obj, AuditLog) and (obj in session.deleted or session.is_modified(obj)):
            raise AuditLogIsAppendOnly("the audit log is append-only: its rows are never changed or deleted")
        if isinstance(obj, PresetVersion) and (obj in session.deleted or session.is_modified(obj)):
            raise PresetVersionIsImmutable("a preset version is never changed or deleted: add a new version")
