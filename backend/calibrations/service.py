"""Starting an MVC trial on a patient's behalf on a device's runtime.

The runtime runs the trial under the bus id ``mvc-<calibration id>`` and ends it with a ``calibrated`` event
(``data.mvc``) or a ``faulted`` / ``stopped`` one; ``backend.calibrations.store.on_event`` records either.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from backend.audit.service import record
from backend.bus.bridge import BusBridge
from backend.db.base import utcnow
from backend.db.models import MvcCalibration, Patient, User
from backend.calibrations.store import bus_id
from backend.sessions.service import SessionError, ask_runtime, refuse_retired
from devices.protocol import RuntimeRequest


async def start(db: Session, bridge: BusBridge, user: User, patient: Patient, device_id: str,
                duration_s: float, timeout: float) -> MvcCalibration:
    refuse_retired(db, device_id)
    entry = bridge.devices.get(device_id)
    if entry is None or not entry.online:
        raise SessionError(409, f"Device {device_id} is not online; switch it on (or start its simulator) and "
                                f"try again")
    if not entry.runtime_online:
        raise SessionError(409, f"No control runtime is running for device {device_id}")
    info = entry.info
    if info is None or not info.emg_channels:
        raise SessionError(409, f"Device {device_id} has no sEMG channels to calibrate")
    calibration = MvcCalibration(patient_id=patient.id, device_id=device_id, channels=list(info.emg_channels),
                                 duration_s=duration_s, status="running", created_by_id=user.id)
    db.add(calibration)
    db.commit()
    reply = await ask_runtime(bridge, device_id, RuntimeRequest(op="calibrate", session_id=bus_id(calibration),
                                                                duration_s=duration_s), timeout)
    if not reply.ok:
        calibration.status, calibration.error, calibration.finished_at = "failed", reply.error, utcnow()
        db.commit()
        raise SessionError(409, reply.error)
    record(db, user, "calibration.start", "mvc_calibration", calibration.id, None,
           {"patient_id": patient.id, "device_id": device_id, "duration_s": duration_s})
    db.commit()
    return calibration
