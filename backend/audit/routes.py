"""``/api/v1/audit`` (admin): read the audit log, newest first, filtered by entity, user, action and time."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from pydantic import AwareDatetime

from backend.audit import service
from backend.audit.schemas import AuditEntry, AuditPage
from backend.deps import AdminUser, DbSession
from backend.limits import Offset, RowId, Text

router = APIRouter(prefix="/audit", tags=["audit"])


@router.get("", response_model=AuditPage)
def list_audit(
    db: DbSession,
    _admin: AdminUser,
    entity: Text | None = None,
    entity_id: Text | None = None,
    user_id: RowId | None = None,
    action: Annotated[Text | None, Query(max_length=64, description='e.g. "session.set_mode", or "session." for '
                                                                     'every session action')] = None,
    since: Annotated[AwareDatetime | None, Query(description="from this time (inclusive; ISO 8601 with zone)")] = None,
    until: Annotated[AwareDatetime | None, Query(description="before this time (exclusive)")] = None,
    offset: Offset = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> AuditPage:
    rows, total = service.list_entries(
        db, entity=entity, entity_id=entity_id, user_id=user_id, action=action, since=since, until=until,
        offset=offset, limit=limit
    )
    return AuditPage(items=[AuditEntry.model_validate(r) for r in rows], total=total)
