"""Starting, stopping and reading therapy sessions; every request to a runtime goes through the bus bridge.

Errors are ``SessionError``s carrying the HTTP status and a message that says what to do next; the
routes only translate them. Parameters are validated here against the controller registry's schema
(the runtime validates them again against the device's limits). A session started from a preset runs
that preset version's parameters with the request's ``params`` over them, and records the version.
"""

from __future__ import annotations

import asyncio
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session, defer, selectinload

from backend.audit.service import record
from backend.calibrations.store import latest_mvc
from backend.bus import BusBridge, RuntimeUnavailable
from backend.db.base import utcnow
from backend.db.models import Patient, Preset, PresetVersion, TherapySession, User
from backend.devices.service import get_registered
from backend.patients.service import get_patient_or_404
from backend.sessions.schemas import SafetyState, SessionCreate, SessionFilter, SessionPublic
from controllers.registry import REGISTRY, ParameterError
from devices.protocol import RuntimeReply, RuntimeRequest

# runtime refusal code → HTTP status
_STATUS_OF_CODE = {"invalid_params": 422, "bad_request": 422, "busy": 409, "device_stopped": 409,
                   "device_offline": 409, "not_running": 409, "wrong_session": 409, "device_refused": 409}
LIVE_STATUSES = ("starting", "running", "paused")


class SessionError(Exception):
    def __init__(self, status_code: int, detail: Any):
        super().__init__(str(detail))
        self.status_code = status_code
        self.detail = detail


def public(session: TherapySession) -> SessionPublic:
    version = session.preset_version if session.preset_version_id is not None else None
    return SessionPublic(
        id=session.id, patient_id=session.patient_id, patient_code=session.patient.code,
        device_id=session.device_id, controller=session.controller, params=session.params, status=session.status,
        supervision=session.supervision, task=session.task, preset_version_id=session.preset_version_id,
        preset_id=version.preset_id if version else None, preset_version=version.version if version else None,
        created_at=session.created_at, started_at=session.started_at, stopped_at=session.stopped_at,
        sample_count=session.sample_count, fault_reason=session.fault_reason,
    )


def get_or_404(db: Session, session_id: int) -> TherapySession:
    session = db.get(TherapySession, session_id)
    if session is None:
        raise SessionError(404, f"Session {session_id} not found")
    return session


def patient_profile(patient: Patient) -> dict[str, Any]:
    """What the runtime needs of the patient (SI)."""
    return {"code": patient.code, "mass_kg": patient.mass_kg, "height_m": patient.height_m,
            "forearm_length_m": patient.forearm_length_m, "affected_side": patient.affected_side,
            "rom_min_rad": patient.rom_min_rad, "rom_max_rad": patient.rom_max_rad}


def validate_params(controller: str, params: dict[str, Any]) -> None:
    spec = REGISTRY.get(controller)
    if spec is None:
        raise SessionError(422, [{"loc": ["body", "controller"], "type": "value_error",
                                  "msg": f"Unknown controller {controller!r}; available: {', '.join(sorted(REGISTRY))}"}])
    try:
        spec.make_params(params)
    except ParameterError as exc:
        loc = ["body", "params", exc.parameter] if exc.parameter else ["body", "params"]
        raise SessionError(422, [{"loc": loc, "type": "value_error", "msg": str(exc)}]) from None


def refuse_retired(db: Session, device_id: str) -> None:
    device = get_registered(db, device_id)
    if device is not None and device.retired:
        raise SessionError(409, f"Device {device_id} is retired from service; pick another device, or ask an "
                                f"administrator to bring it back")


def preset_version_for(db: Session, body: SessionCreate, patient: Patient) -> PresetVersion | None:
    """The preset version a session starts from (``preset_version_id``, or ``preset_id``'s newest), checked to
    be the patient's, the controller's and not archived; None without a preset."""
    if body.preset_version_id is not None:
        field, version = "preset_version_id", db.get(PresetVersion, body.preset_version_id)
        if version is None:
            raise SessionError(404, f"Preset version {body.preset_version_id} not found")
        preset = version.preset
    elif body.preset_id is not None:
        field, preset = "preset_id", db.get(Preset, body.preset_id)
        if preset is None:
            raise SessionError(404, f"Preset {body.preset_id} not found")
        version = preset.latest
    else:
        return None
    name = preset.label
    if preset.patient_id != patient.id:
        raise SessionError(422, [{"loc": ["body", field], "type": "value_error",
                                  "msg": f"{name} belongs to patient {preset.patient.code}, not to {patient.code}"}])
    if preset.controller != body.controller:
        raise SessionError(422, [{"loc": ["body", field], "type": "value_error",
                                  "msg": f"{name} is for controller {preset.controller}, not {body.controller}"}])
    if preset.archived:
        raise SessionError(409, f"{name} is archived; a clinician may restore it, or choose another preset")
    return version


def _refusal(reply: RuntimeReply) -> SessionError:
    status = _STATUS_OF_CODE.get(reply.code, 409)
    if status == 422:
        return SessionError(422, [{"loc": ["body", "params"], "type": "value_error", "msg": reply.error}])
    return SessionError(status, reply.error or f"the runtime refused {reply.op}")


async def ask_runtime(bridge: BusBridge, device_id: str, request: RuntimeRequest, timeout: float) -> RuntimeReply:
    try:
        return await asyncio.to_thread(bridge.runtime_request, device_id, request, timeout)
    except RuntimeUnavailable as exc:
        raise SessionError(504, str(exc)) from None


async def start(db: Session, bridge: BusBridge, user: User, body: SessionCreate, timeout: float) -> TherapySession:
    patient = get_patient_or_404(db, body.patient_id)
    version = preset_version_for(db, body, patient)
    params = {**version.params, **body.params} if version is not None else dict(body.params)
    validate_params(body.controller, params)
    refuse_retired(db, body.device_id)
    entry = bridge.devices.get(body.device_id)
    if entry is None:
        raise SessionError(404, f"Device {body.device_id} is not known: no device node with that id has joined "
                                f"the bus. Check the device id, or start its device node")
    if not entry.online:
        raise SessionError(409, f"Device {body.device_id} is offline; switch it on (or start its simulator) "
                                f"and try again")
    if not entry.runtime_online:
        raise SessionError(409, f"No control runtime is running for device {body.device_id}; start "
                                f"`python -m controllers.runtime --device {body.device_id}`")
    busy = db.scalar(select(TherapySession).where(TherapySession.device_id == body.device_id,
                                                  TherapySession.status.in_(LIVE_STATUSES)))
    if busy is not None:
        raise SessionError(409, f"Device {body.device_id} is busy with session {busy.id}; stop it first")
    session = TherapySession(patient_id=patient.id, device_id=body.device_id, controller=body.controller,
                             params=params, status="starting", supervision=body.supervision,
                             task=body.task, created_by_id=user.id,
                             preset_version_id=version.id if version is not None else None)
    db.add(session)
    db.commit()
    profile = patient_profile(patient)
    mvc = latest_mvc(db, patient.id, entry.info.emg_channels) if entry.info is not None else None
    if mvc is not None:  # the patient's own calibration; without one the device's nominal values are used
        profile["mvc"] = mvc
    request = RuntimeRequest(op="start", session_id=str(session.id), controller=body.controller,
                             params=params, patient=profile, supervision=body.supervision)
    try:
        reply = await ask_runtime(bridge, body.device_id, request, timeout)
        if not reply.ok:
            raise _refusal(reply)
    except SessionError:
        db.delete(session)  # it never ran: nothing to keep
        db.commit()
        raise
    session.status, session.started_at = "running", utcnow()
    record(db, user, "session.start", "session", session.id, None,
           {"patient_id": patient.id, "device_id": body.device_id, "controller": body.controller,
            "params": params, "supervision": body.supervision, "task": body.task,
            "preset_version_id": session.preset_version_id})
    db.commit()
    return session


async def stop(db: Session, bridge: BusBridge, user: User, session: TherapySession, timeout: float) -> TherapySession:
    if session.status not in LIVE_STATUSES:
        raise SessionError(409, f"Session {session.id} is not running (it is {session.status})")
    reply = await ask_runtime(bridge, session.device_id,
                              RuntimeRequest(op="stop", session_id=str(session.id), reason=f"stopped by {user.username}"),
                              timeout)
    if not reply.ok and reply.code not in ("not_running", "wrong_session"):
        raise _refusal(reply)
    db.refresh(session)
    if session.status in LIVE_STATUSES:
        session.status, session.stopped_at = "stopped", utcnow()
        if not reply.ok:
            session.fault_reason = f"the runtime no longer ran this session ({reply.error})"
    record(db, user, "session.stop", "session", session.id, {"status": "running"}, {"status": session.status})
    db.commit()
    return session


def list_sessions(db: Session, filters: SessionFilter) -> tuple[list[TherapySession], int]:
    """One page, newest first. The page's patients and preset versions come in one query each (not one per
    session), and the summaries, which the list does not show, stay in the database."""
    query = select(TherapySession)
    if filters.patient_id is not None:
        query = query.where(TherapySession.patient_id == filters.patient_id)
    if filters.device_id is not None:
        query = query.where(TherapySession.device_id == filters.device_id)
    if filters.controller is not None:
        query = query.where(TherapySession.controller == filters.controller)
    if filters.status:
        query = query.where(TherapySession.status.in_(filters.status))
    if filters.created_from is not None:
        query = query.where(TherapySession.created_at >= filters.created_from)
    if filters.created_to is not None:
        query = query.where(TherapySession.created_at < filters.created_to)
    total = db.scalar(query.with_only_columns(func.count(TherapySession.id))) or 0
    page = (query.order_by(TherapySession.id.desc()).offset(filters.offset).limit(filters.limit)
            .options(selectinload(TherapySession.patient), selectinload(TherapySession.preset_version),
                     defer(TherapySession.summary)))
    rows = db.scalars(page).all()
    return list(rows), total


async def control(db: Session, bridge: BusBridge, user: User, session: TherapySession, request: RuntimeRequest,
                  timeout: float) -> TherapySession:
    """Forward a therapist's request (pause, resume, set_mode, set_params, estop) to the session's runtime.

    The runtime answers with its ack once the change is in its loop (or refuses); the record follows it.
    """
    if session.status not in ("running", "paused"):
        raise SessionError(409, f"Session {session.id} is not running (it is {session.status})")
    if request.op == "set_params":
        validate_params(session.controller, {**session.params, **request.params})
    reply = await ask_runtime(bridge, session.device_id, request, timeout)
    if not reply.ok:
        raise _refusal(reply)
    db.refresh(session)
    before: dict[str, Any] = {"status": session.status}
    after: dict[str, Any] = {}
    if request.op == "pause":
        session.status = "paused"
    elif request.op == "resume":
        session.status = "running"
    elif request.op == "set_params":
        before = {name: session.params.get(name) for name in request.params}
        session.params = {**session.params, **request.params}  # a new dict: JSON columns track assignment
        after = dict(request.params)
    elif request.op == "set_mode":
        before, after = {"forced_mode": None}, {"forced_mode": request.mode}
    elif request.op == "estop":
        session.status, session.stopped_at = "faulted", utcnow()
        session.fault_reason = f"E-stop by {user.username}"
    after = after or {"status": session.status}
    record(db, user, f"session.{request.op}", "session", session.id, before, after)
    db.commit()
    return session


def safety(bridge: BusBridge, session: TherapySession, timeout: float) -> SafetyState:
    """The session's safety state now: its device's status off the bus, its runtime's supervisor counts when
    the runtime answers within ``timeout`` s and runs this session (blocking: call from a worker thread)."""
    entry = bridge.devices.get(session.device_id)
    state = entry.state if entry is not None else None
    status = bridge.runtime_status(session.device_id, timeout) if entry is not None and entry.runtime_online else None
    ours = status is not None and status.session_id == str(session.id)
    return SafetyState(
        device_online=entry.online if entry is not None else False,
        device_status=entry.status if entry is not None else "offline",
        device_reason=state.reason if state is not None else "",
        runtime_online=entry.runtime_online if entry is not None else False,
        runtime_answered=status is not None,
        runtime_state=status.state if ours else "",
        backend_online=status.backend_online if status is not None else None,
        supervision=session.supervision,
        rate_limited=status.rate_limited if ours else 0,
        saturated=status.saturated if ours else 0,
        states_missed=status.states_missed if ours else 0,
        fault=status.fault if ours else "",
    )
