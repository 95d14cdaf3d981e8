"""Request and response bodies of the presets: ``/api/v1/patients/{id}/presets`` and ``/api/v1/presets``."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, StringConstraints

from backend.limits import Text

Name = Annotated[Text, StringConstraints(strip_whitespace=True, min_length=1, max_length=100)]
Note = Annotated[Text, Field(max_length=2000, description="Why these parameters (shown in the version list)")]
Params = Annotated[dict[str, Any], Field(description="The controller's parameters (its schema at "
                                                     "GET /api/v1/controllers); those left out take their default")]


class PresetCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Name
    controller: Text = Field(min_length=1, max_length=64)
    params: Params
    note: Note = ""


class VersionCreate(BaseModel):
    """A new version: the preset's complete parameters from now on (not a change to the last version's)."""

    model_config = ConfigDict(extra="forbid")

    params: Params
    note: Note = ""


class PresetUpdate(BaseModel):
    """Archive a preset (it leaves the lists and no session starts from it) or restore it."""

    model_config = ConfigDict(extra="forbid")

    archived: bool


class VersionOut(BaseModel):
    id: int
    preset_id: int
    version: int = Field(description="1 for the preset's first parameters, then 2, 3 …")
    params: dict[str, Any]
    note: str
    created_by: str = Field(description="Username of who saved this version")
    created_at: datetime


class PresetOut(BaseModel):
    id: int
    patient_id: int
    name: str
    controller: str
    archived: bool
    created_by: str
    created_at: datetime
    version_count: int
    latest: VersionOut = Field(description="The newest version: the one a session started from the preset runs")


class PresetDetail(PresetOut):
    versions: list[VersionOut] = Field(description="Every version, oldest first")
