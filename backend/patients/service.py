"""Patient records: search, create, change (every change audited in the same transaction)."""

from __future__ import annotations

from typing import Any

from fastapi import HTTPException, status
from sqlalchemy import func, or_, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from backend.audit import changes, record
from backend.db import Patient, User
from backend.patients.schemas import PatientCreate, PatientOut, PatientUpdate, check_rom


class PatientNotFound(LookupError):
    def __init__(self, patient_id: int) -> None:
        super().__init__(f"Patient {patient_id} not found")
        self.patient_id = patient_id


class PatientCodeTaken(ValueError):
    def __init__(self, code: str) -> None:
        super().__init__(f"A patient with code {code} already exists")
        self.code = code


class InvalidPatient(ValueError):
    """A change that passes field validation but not the record as a whole (e.g. ROM limits out of order)."""


def snapshot(patient: Patient) -> dict[str, Any]:
    """The patient's fields as the API shows them (used for audit before/after)."""
    return PatientOut.model_validate(patient).model_dump(mode="json", exclude={"id", "created_at", "updated_at"})


def get_patient(db: Session, patient_id: int) -> Patient:
    """The patient, or PatientNotFound ("Patient 42 not found")."""
    patient = db.get(Patient, patient_id)
    if patient is None:
        raise PatientNotFound(patient_id)
    return patient


def get_patient_or_404(db: Session, patient_id: int) -> Patient:
    """For other routers (sessions …): the patient, or an HTTP 404 with the standard message."""
    try:
        return get_patient(db, patient_id)
    except PatientNotFound as exc:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(exc)) from None


def get_by_code(db: Session, code: str) -> Patient | None:
    return db.scalar(select(Patient).where(Patient.code == code))


def list_patients(
    db: Session, *, q: str = "", offset: int = 0, limit: int = 50, include_archived: bool = False
) -> tuple[list[Patient], int]:
    """Patients by code, filtered by a case-insensitive substring of the code or the name."""
    query = select(Patient)
    if not include_archived:
        query = query.where(Patient.archived.is_(False))
    q = q.strip()
    if q:
        needle = q.lower()
        query = query.where(
            or_(
                func.lower(Patient.code).contains(needle, autoescape=True),
                func.lower(Patient.full_name).contains(needle, autoescape=True),
            )
        )
    total = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.scalars(query.order_by(Patient.code, Patient.id).offset(offset).limit(limit)).all()
    return list(rows), total


def _commit_or_conflict(db: Session, code: str) -> None:
    try:
        db.commit()
    except IntegrityError:
        db.rollback()
        if get_by_code(db, code) is not None:  # a concurrent insert won the race
            raise PatientCodeTaken(code) from None
        raise


def create_patient(db: Session, data: PatientCreate, user: User | None, *, commit: bool = True) -> Patient:
    """A new patient record (raises PatientCodeTaken). ``user`` None: the system did it."""
    if get_by_code(db, data.code) is not None:
        raise PatientCodeTaken(data.code)
    patient = Patient(**data.model_dump())
    db.add(patient)
    db.flush()
    record(db, user, "patient.create", "patient", patient.id, None, snapshot(patient))
    if commit:
        _commit_or_conflict(db, data.code)
    return patient


def update_patient(db: Session, patient: Patient, data: PatientUpdate, user: User | None) -> Patient:
    values = data.changes()
    if "code" in values and values["code"] != patient.code and get_by_code(db, str(values["code"])) is not None:
        raise PatientCodeTaken(str(values["code"]))
    rom_min = values.get("rom_min_rad", patient.rom_min_rad)
    rom_max = values.get("rom_max_rad", patient.rom_max_rad)
    try:
        check_rom(rom_min, rom_max)  # type: ignore[arg-type]
    except ValueError as exc:
        raise InvalidPatient(str(exc)) from None
    before = snapshot(patient)
    for name, value in values.items():
        setattr(patient, name, value)
    old, new = changes(before, snapshot(patient))
    if not new:
        return patient  # nothing changed: no write, no audit row
    action = "patient.update"
    if set(new) == {"archived"}:
        action = "patient.archive" if new["archived"] else "patient.unarchive"
    record(db, user, action, "patient", patient.id, old, new)
    _commit_or_conflict(db, patient.code)
    return patient
