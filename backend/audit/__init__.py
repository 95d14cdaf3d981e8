"""The append-only audit log: ``record(db, user, action, entity, entity_id, before, after)``."""

from backend.audit.service import changes, list_entries, record

__all__ = ["changes", "list_entries", "record"]
