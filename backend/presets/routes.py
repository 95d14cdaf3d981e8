"""Presets: ``/api/v1/patients/{id}/presets`` (a patient's, and new ones) and ``/api/v1/presets/{id}`` (one
preset, its versions, a new version, archive). Everyone signed in reads; admins and clinicians create and
change. Parameters are checked against the controller's schema and the device's limits (422 naming the
parameter and the bound)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request, status

from backend.deps import ClinicianUser, CurrentUser, DbSession
from backend.limits import RowId, Text
from backend.patients.service import get_patient_or_404
from backend.presets import service
from backend.presets.schemas import PresetCreate, PresetDetail, PresetOut, PresetUpdate, VersionCreate, VersionOut
from backend.sessions.routes import raise_http
from backend.sessions.service import SessionError

router = APIRouter(tags=["presets"])

_NOT_FOUND = {404: {"description": "Preset not found"}}
_INVALID = {422: {"description": "A parameter outside the controller's schema or the device's limits"}}


def _get(db, preset_id: RowId):
    try:
        return service.get_or_404(db, preset_id)
    except SessionError as exc:
        raise_http(exc)


@router.get("/patients/{patient_id}/presets", response_model=list[PresetOut],
            responses={404: {"description": "Patient not found"}})
def list_presets(patient_id: RowId, db: DbSession, _user: CurrentUser,
                 controller: Annotated[Text | None, Query(max_length=64, description="Only this controller's")] = None,
                 include_archived: bool = False) -> list[PresetOut]:
    """The patient's presets by name, each with its newest version."""
    get_patient_or_404(db, patient_id)
    rows = service.list_presets(db, patient_id, controller=controller, include_archived=include_archived)
    return [service.preset_out(p) for p in rows]


@router.post("/patients/{patient_id}/presets", response_model=PresetDetail, status_code=status.HTTP_201_CREATED,
             responses={404: {"description": "Patient not found"}, 409: {"description": "Name taken"}, **_INVALID})
async def create_preset(patient_id: RowId, body: PresetCreate, request: Request, db: DbSession,
                        user: ClinicianUser) -> PresetDetail:
    """A new preset with its version 1."""
    patient = get_patient_or_404(db, patient_id)
    infos = await service.device_infos(getattr(request.app.state, "bus", None), body.controller)
    try:
        preset = service.create(db, patient, body, user, infos)
    except SessionError as exc:
        raise_http(exc)
    return service.preset_detail(preset)


@router.get("/presets/{preset_id}", response_model=PresetDetail, responses=_NOT_FOUND)
def get_preset(preset_id: RowId, db: DbSession, _user: CurrentUser) -> PresetDetail:
    return service.preset_detail(_get(db, preset_id))


@router.patch("/presets/{preset_id}", response_model=PresetDetail, responses=_NOT_FOUND)
def update_preset(preset_id: RowId, body: PresetUpdate, db: DbSession, user: ClinicianUser) -> PresetDetail:
    """``{"archived": true}`` archives the preset (it leaves the lists; no session starts from it), ``false``
    restores it."""
    preset = service.set_archived(db, _get(db, preset_id), body.archived, user)
    return service.preset_detail(preset)


@router.get("/presets/{preset_id}/versions", response_model=list[VersionOut], responses=_NOT_FOUND)
def list_versions(preset_id: RowId, db: DbSession, _user: CurrentUser) -> list[VersionOut]:
    return [service.version_out(v) for v in _get(db, preset_id).versions]


@router.post("/presets/{preset_id}/versions", response_model=VersionOut, status_code=status.HTTP_201_CREATED,
             responses={**_NOT_FOUND, 409: {"description": "The preset is archived"}, **_INVALID})
async def add_version(preset_id: RowId, body: VersionCreate, request: Request, db: DbSession,
                      user: ClinicianUser) -> VersionOut:
    """A new version with these parameters (complete, not a change to the last version's); earlier versions
    stay as they were, and sessions keep the version they ran."""
    preset = _get(db, preset_id)
    infos = await service.device_infos(getattr(request.app.state, "bus", None), preset.controller)
    try:
        version = service.add_version(db, preset, body, user, infos)
    except SessionError as exc:
        raise_http(exc)
    return service.version_out(version)


@router.get("/presets/{preset_id}/versions/{version}", response_model=VersionOut,
            responses={404: {"description": "Preset or version not found"}})
def get_version(preset_id: RowId, version: RowId, db: DbSession, _user: CurrentUser) -> VersionOut:
    preset = _get(db, preset_id)
    try:
        return service.version_out(service.get_version_or_404(db, preset, version))
    except SessionError as exc:
        raise_http(exc)
