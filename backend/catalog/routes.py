"""``/api/v1/controllers``: the available control laws and their parameter JSON Schemas (drive the forms)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from backend.deps import CurrentUser
from controllers.registry import list_controllers

router = APIRouter(prefix="/controllers", tags=["controllers"])


@router.get("")
def get_controllers(_user: CurrentUser) -> list[dict[str, Any]]:
    return list_controllers()
