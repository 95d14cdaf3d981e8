"""The calibrations table's side of the bus: a trial's end recorded from its event, and the MVC values a
session on a device's channels uses (the newest finished trial on the same channels)."""

from __future__ import annotations

import logging

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from backend.audit.service import record
from backend.db.base import utcnow
from backend.db.models import MvcCalibration
from devices.protocol import SessionEvent

log = logging.getLogger(__name__)

BUS_PREFIX = "mvc-"  # the runtime runs calibration N under the bus id mvc-N


def bus_id(calibration: MvcCalibration) -> str:
    return f"{BUS_PREFIX}{calibration.id}"


def on_event(sessions: sessionmaker[Session], event: SessionEvent) -> None:
    """Record the end of a trial (a bus event sink; other sessions' events are ignored)."""
    if not event.session_id.startswith(BUS_PREFIX) or event.kind not in ("calibrated", "faulted", "stopped"):
        return
    try:
        pk = int(event.session_id[len(BUS_PREFIX):])
    except ValueError:
        return
    with sessions() as db:
        calibration = db.get(MvcCalibration, pk)
        if calibration is None or calibration.status != "running":
            return
        if event.kind == "calibrated":
            calibration.status, calibration.mvc_mV = "done", [float(v) for v in event.data.get("mvc", [])]
        else:
            calibration.status, calibration.error = "failed", event.message
        calibration.finished_at = utcnow()
        record(db, None, f"calibration.{calibration.status}", "mvc_calibration", pk, {"status": "running"},
               {"status": calibration.status, "mvc_mV": calibration.mvc_mV, "error": calibration.error})
        db.commit()
    log.info("calibration %s %s", pk, event.kind)


def latest_mvc(db: Session, patient_id: int, channels: list[str]) -> list[float] | None:
    """The newest finished calibration of the patient on these channels (mV, channel order), or None."""
    rows = db.scalars(select(MvcCalibration).where(MvcCalibration.patient_id == patient_id,
                                                   MvcCalibration.status == "done")
                      .order_by(MvcCalibration.id.desc()))
    return next((list(c.mvc_mV) for c in rows if list(c.channels) == list(channels) and c.mvc_mV), None)
