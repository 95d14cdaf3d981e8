"""A patient's progress across sessions: every ended session with the summary numbers its charts plot."""

from __future__ import annotations

import math
from typing import Any, get_args

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.db.models import TherapySession
from backend.patients.schemas import EndedStatus, PatientProgress, ProgressSession, ProgressSummary
from devices.protocol.columns import COLUMNS_BY_CONTROLLER

ENDED_STATUSES: tuple[str, ...] = get_args(EndedStatus)


def _number(value: Any) -> float | None:
    """A finite number of a stored summary, else None (a summary is JSON: anything else means "not measured")."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def _numbers(value: Any) -> list[float | None]:
    return [_number(v) for v in value] if isinstance(value, list) else []


def _summary(stored: dict[str, Any] | None) -> ProgressSummary | None:
    if not isinstance(stored, dict):
        return None
    xy = stored.get("mean_abs_error_xy")
    return ProgressSummary(
        mean_abs_error=_numbers(stored.get("mean_abs_error")),
        mean_abs_error_xy=_numbers(xy) if isinstance(xy, list) else None,
        mean_stiffness=_numbers(stored.get("mean_stiffness")),
        mean_stiffness_ref=_numbers(stored.get("mean_stiffness_ref")),
        patient_in_charge_share=_number(stored.get("patient_in_charge_share")),
        range_of_motion=_numbers(stored.get("range_of_motion")),
    )


def _stiffness_unit(controller: str) -> str:
    return next((c.unit for c in COLUMNS_BY_CONTROLLER.get(controller, ()) if c.name == "stiffness_0"), "")


def _point(session: TherapySession) -> ProgressSession:
    start = session.started_at or session.created_at
    if session.started_at is not None and session.stopped_at is not None:
        duration = max(0.0, (session.stopped_at - session.started_at).total_seconds())
    else:
        duration = _number((session.summary or {}).get("duration_s")) if isinstance(session.summary, dict) else None
    return ProgressSession(
        id=session.id, started_at=start, stopped_at=session.stopped_at, duration_s=duration,
        status=session.status, controller=session.controller, device_id=session.device_id,
        stiffness_unit=_stiffness_unit(session.controller), summary=_summary(session.summary),
    )


def progress(db: Session, patient_id: int, *, offset: int = 0, limit: int = 200) -> PatientProgress:
    """The patient's ended sessions (stopped, faulted, interrupted): the newest ``limit`` after skipping the
    ``offset`` newest, returned oldest first, and how many there are in all."""
    query = select(TherapySession).where(TherapySession.patient_id == patient_id,
                                         TherapySession.status.in_(ENDED_STATUSES))
    total = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    start = func.coalesce(TherapySession.started_at, TherapySession.created_at)
    rows = db.scalars(query.order_by(start.desc(), TherapySession.id.desc()).offset(offset).limit(limit)).all()
    return PatientProgress(patient_id=patient_id, items=[_point(s) for s in reversed(rows)], total=total)
