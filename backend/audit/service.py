"""The audit log: every change records who, when, what, and the values before → after.

``record`` adds the row to the caller's session, so it commits (or rolls back) with the change it describes.
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime
from typing import Any

from pydantic_core import to_jsonable_python
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.audit.client import client_address
from backend.db import AuditLog, User


def _json(value: Mapping[str, Any] | None) -> dict[str, Any] | None:
    return None if value is None else to_jsonable_python(dict(value))


def record(
    db: Session,
    user: User | None,
    action: str,
    entity: str,
    entity_id: object,
    before: Mapping[str, Any] | None,
    after: Mapping[str, Any] | None,
) -> AuditLog:
    """Add an audit row (``user`` None: the system did it). Values are made JSON-safe (datetimes → ISO text);
    the client address is the current request's (``backend.audit.client``), None outside a request.

    Convention: ``action`` is ``"<entity>.<verb>"`` (``patient.create``, ``patient.update``,
    ``session.start`` …); for a creation ``before`` is None; for an update both hold only the fields changed.
    """
    row = AuditLog(
        user_id=None if user is None else user.id,
        action=action,
        entity=entity,
        entity_id=str(entity_id),
        before=_json(before),
        after=_json(after),
        client_address=client_address.get(),
    )
    db.add(row)
    return row


def changes(before: Mapping[str, Any], after: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The fields whose values differ, as ``(before, after)`` dicts for :func:`record`."""
    keys = [k for k in after if k not in before or before[k] != after[k]]
    return {k: before.get(k) for k in keys}, {k: after[k] for k in keys}


def list_entries(
    db: Session,
    *,
    entity: str | None = None,
    entity_id: str | None = None,
    user_id: int | None = None,
    action: str | None = None,
    since: datetime | None = None,
    until: datetime | None = None,
    offset: int = 0,
    limit: int = 50,
) -> tuple[list[AuditLog], int]:
    """Newest first; ``action`` ending in ``.`` matches every verb of an entity (``"session."``);
    ``since`` inclusive, ``until`` exclusive."""
    query = select(AuditLog)
    if since is not None:
        query = query.where(AuditLog.at >= since)
    if until is not None:
        query = query.where(AuditLog.at < until)
    if entity is not None:
        query = query.where(AuditLog.entity == entity)
    if entity_id is not None:
        query = query.where(AuditLog.entity_id == entity_id)
    if user_id is not None:
        query = query.where(AuditLog.user_id == user_id)
    if action is not None:
        query = query.where(AuditLog.action.startswith(action, autoescape=True) if action.endswith(".")
                            else AuditLog.action == action)
    total = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.scalars(query.order_by(AuditLog.id.desc()).offset(offset).limit(limit)).all()
    return list(rows), total
