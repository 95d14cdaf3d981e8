"""Database layer: the declarative ``Base``, every model, engine/session factories and migrations.

``from backend.db import Base, User, Patient, Preset, PresetVersion, TherapySession, SessionEvent, TelemetryChunk,
TelemetryEnvelope, AuditLog``.
"""

from backend.db.base import NAMING_CONVENTION, Base, UTCDateTime, utcnow
from backend.db.engine import create_db_engine, create_session_factory, normalize_url
from backend.db.models import (
    ROLES,
    SESSION_STATUSES,
    SIDES,
    AuditLog,
    AuditLogIsAppendOnly,
    MvcCalibration,
    Patient,
    Preset,
    PresetVersion,
    PresetVersionIsImmutable,
    SessionEvent,
    TelemetryChunk,
    TelemetryEnvelope,
    TherapySession,
    User,
)

__all__ = [
    "NAMING_CONVENTION",
    "ROLES",
    "SESSION_STATUSES",
    "SIDES",
    "AuditLog",
    "AuditLogIsAppendOnly",
    "Base",
    "MvcCalibration",
    "Patient",
    "Preset",
    "PresetVersion",
    "PresetVersionIsImmutable",
    "SessionEvent",
    "TelemetryChunk",
    "TelemetryEnvelope",
    "TherapySession",
    "UTCDateTime",
    "User",
    "create_db_engine",
    "create_session_factory",
    "normalize_url",
    "utcnow",
]
