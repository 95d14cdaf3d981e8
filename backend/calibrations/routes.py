"""``/api/v1/patients/{id}/calibrations``: the MVC trials of a patient. Clinicians and therapists start one
on an online device (the answer comes at once, with status ``running``; poll the calibration until it is
``done`` or ``failed``); everyone signed in reads them."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, WebSocket, status
from sqlalchemy import select

from backend.calibrations.store import bus_id
from backend.live.tasks import relay, signed_in

from backend.calibrations import service
from backend.calibrations.schemas import CalibrationCreate, CalibrationOut
from backend.db.models import MvcCalibration, User
from backend.deps import CurrentUser, DbSession, SettingsDep, bus_of, require_roles
from backend.limits import RowId
from backend.patients.service import get_patient_or_404
from backend.sessions.service import SessionError

router = APIRouter(prefix="/patients/{patient_id}/calibrations", tags=["calibrations"])
Calibrator = Annotated[User, Depends(require_roles("clinician", "therapist"))]


@router.post("", response_model=CalibrationOut, status_code=status.HTTP_202_ACCEPTED,
             responses={404: {"description": "Patient not found"}, 409: {"description": "Device not ready"},
                        504: {"description": "The runtime did not answer"}})
async def start_calibration(patient_id: RowId, body: CalibrationCreate, request: Request, db: DbSession,
                            user: Calibrator, settings: SettingsDep) -> CalibrationOut:
    patient = get_patient_or_404(db, patient_id)
    try:
        calibration = await service.start(db, bus_of(request), user, patient, body.device_id, body.duration_s,
                                          settings.runtime_timeout_s)
    except SessionError as exc:
        raise HTTPException(exc.status_code, exc.detail) from None
    return CalibrationOut.model_validate(calibration)


@router.get("", response_model=list[CalibrationOut])
def list_calibrations(patient_id: RowId, db: DbSession, _user: CurrentUser) -> list[CalibrationOut]:
    get_patient_or_404(db, patient_id)
    rows = db.scalars(select(MvcCalibration).where(MvcCalibration.patient_id == patient_id)
                      .order_by(MvcCalibration.id.desc()))
    return [CalibrationOut.model_validate(c) for c in rows]


@router.get("/{calibration_id}", response_model=CalibrationOut, responses={404: {"description": "Not found"}})
def get_calibration(patient_id: RowId, calibration_id: RowId, db: DbSession, _user: CurrentUser) -> CalibrationOut:
    calibration = db.get(MvcCalibration, calibration_id)
    if calibration is None or calibration.patient_id != patient_id:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"Calibration {calibration_id} of patient {patient_id} "
                                                       f"not found")
    return CalibrationOut.model_validate(calibration)


@router.websocket("/{calibration_id}/live")
async def live(websocket: WebSocket, patient_id: RowId, calibration_id: RowId, token: str = "") -> None:
    """The trial's live sEMG envelopes (``telemetry`` messages, columns ``mvc_envelope_<channel>``, mV) and
    its events, as the session live socket sends them."""
    with websocket.app.state.sessionmaker() as db:
        if not await signed_in(websocket, db, token):
            return
        calibration = db.get(MvcCalibration, calibration_id)
        if calibration is None or calibration.patient_id != patient_id:
            await websocket.close(code=4404, reason=f"Calibration {calibration_id} not found")
            return
        first = {"type": "status", "status": calibration.status}
        key = bus_id(calibration)
    await relay(websocket, websocket.app.state.live, key, first)
