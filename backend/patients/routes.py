"""``/api/v1/patients``: everyone signed in reads; admins and clinicians create and change."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, status

from backend.audit import record
from backend.deps import ClinicianUser, CurrentUser, DbSession
from backend.limits import NulFree, Offset, RowId
from backend.patients import progress, service
from backend.patients.schemas import PatientCreate, PatientOut, PatientPage, PatientProgress, PatientUpdate

router = APIRouter(prefix="/patients", tags=["patients"])

_NOT_FOUND = {404: {"description": "Patient not found"}}


@router.get("", response_model=PatientPage)
def list_patients(
    db: DbSession,
    _user: CurrentUser,
    q: Annotated[str, Query(max_length=200, description="Part of the code or the name"), NulFree] = "",
    offset: Offset = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    include_archived: bool = False,
) -> PatientPage:
    rows, total = service.list_patients(db, q=q, offset=offset, limit=limit, include_archived=include_archived)
    return PatientPage(items=[PatientOut.model_validate(p) for p in rows], total=total)


@router.post(
    "", response_model=PatientOut, status_code=status.HTTP_201_CREATED, responses={409: {"description": "Code taken"}}
)
def create_patient(body: PatientCreate, db: DbSession, user: ClinicianUser) -> PatientOut:
    try:
        patient = service.create_patient(db, body, user)
    except service.PatientCodeTaken as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return PatientOut.model_validate(patient)


@router.get("/{patient_id}", response_model=PatientOut, responses=_NOT_FOUND)
def get_patient(patient_id: RowId, db: DbSession, user: CurrentUser) -> PatientOut:
    """One patient's record; who opened it is audited (``patient.view``)."""
    patient = service.get_patient_or_404(db, patient_id)
    record(db, user, "patient.view", "patient", patient.id, None, None)
    db.commit()
    return PatientOut.model_validate(patient)


@router.patch("/{patient_id}", response_model=PatientOut, responses={**_NOT_FOUND, 409: {"description": "Code taken"}})
def update_patient(patient_id: RowId, body: PatientUpdate, db: DbSession, user: ClinicianUser) -> PatientOut:
    patient = service.get_patient_or_404(db, patient_id)
    try:
        patient = service.update_patient(db, patient, body, user)
    except service.PatientCodeTaken as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    except service.InvalidPatient as exc:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, str(exc)) from None
    return PatientOut.model_validate(patient)


@router.get("/{patient_id}/progress", response_model=PatientProgress, responses=_NOT_FOUND)
def get_progress(
    patient_id: RowId,
    db: DbSession,
    _user: CurrentUser,
    offset: Annotated[Offset, Query(description="Skip this many of the newest ended sessions")] = 0,
    limit: Annotated[int, Query(ge=1, le=500, description="At most this many sessions")] = 200,
) -> PatientProgress:
    """The patient's ended sessions (stopped, faulted, interrupted) with the summary numbers the progress
    charts plot, oldest first: the newest ``limit`` after skipping the ``offset`` newest."""
    service.get_patient_or_404(db, patient_id)
    return progress.progress(db, patient_id, offset=offset, limit=limit)
