"""``/api/v1/sessions``: start, list, read, stop; recorded telemetry and events; the live WebSocket."""

from __future__ import annotations

import io
import math
from collections.abc import Iterator
from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Query, Request, WebSocket, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import StreamingResponse
from sqlalchemy import select

from backend.audit import record
from backend.db.models import SessionEvent, TherapySession, User
from backend.deps import CurrentUser, DbSession, SettingsDep, bus_of, require_roles
from backend.limits import RowId
from backend.live.tasks import relay, signed_in
from backend.sessions import service, telemetry
from backend.sessions.schemas import (
    EventPublic,
    ModeChange,
    ReplayFrame,
    ReplaySeek,
    SafetyState,
    SessionCreate,
    SessionFilter,
    SessionList,
    SessionPublic,
    Telemetry,
    ViewerLink,
)
from backend.sessions.service import SessionError
from backend.viewer.routes import create_ticket, new_viewer_key, viewer_url
from backend.viewer.service import ViewerError
from devices.protocol import RuntimeRequest
from devices.protocol.recording import write_preamble, write_rows

router = APIRouter(prefix="/sessions", tags=["sessions"])
# clinicians manage sessions, therapists run them (docs/architecture.md; the full matrix comes with roles)
SessionRunner = Annotated[User, Depends(require_roles("clinician", "therapist"))]


def raise_http(exc: SessionError) -> None:
    """A service error as the HTTP answer: a 422 with a list of errors in the app's validation shape."""
    if exc.status_code == 422 and isinstance(exc.detail, list):  # same shape as FastAPI's own validation errors
        raise RequestValidationError(exc.detail) from None
    raise HTTPException(exc.status_code, exc.detail) from None


@router.post("", response_model=SessionPublic, status_code=status.HTTP_201_CREATED,
             responses={404: {"description": "Unknown patient or device"},
                        409: {"description": "Device offline or busy"}, 504: {"description": "Runtime silent"}})
async def create_session(body: SessionCreate, request: Request, db: DbSession, user: SessionRunner,
                         settings: SettingsDep) -> SessionPublic:
    try:
        session = await service.start(db, bus_of(request), user, body, settings.runtime_timeout_s)
    except SessionError as exc:
        raise_http(exc)
    return service.public(session)


@router.get("", response_model=SessionList)
def list_sessions(db: DbSession, _user: CurrentUser, query: Annotated[SessionFilter, Query()]) -> SessionList:
    """Newest first, filtered by patient, device, controller, status and the time the session was created."""
    rows, total = service.list_sessions(db, query)
    return SessionList(items=[service.public(s) for s in rows], total=total)


def _get(db, session_id: int) -> TherapySession:
    try:
        return service.get_or_404(db, session_id)
    except SessionError as exc:
        raise_http(exc)


@router.get("/{session_id}", response_model=SessionPublic)
def get_session(session_id: RowId, db: DbSession, _user: CurrentUser) -> SessionPublic:
    return service.public(_get(db, session_id))


@router.post("/{session_id}/stop", response_model=SessionPublic)
async def stop_session(session_id: RowId, request: Request, db: DbSession, user: SessionRunner,
                       settings: SettingsDep) -> SessionPublic:
    session = _get(db, session_id)
    try:
        session = await service.stop(db, bus_of(request), user, session, settings.runtime_timeout_s)
    except SessionError as exc:
        raise_http(exc)
    return service.public(session)


async def _control(session_id: int, request: Request, db, user: User, settings, runtime_request) -> SessionPublic:
    session = _get(db, session_id)
    try:
        session = await service.control(db, bus_of(request), user, session, runtime_request,
                                        settings.runtime_timeout_s)
    except SessionError as exc:
        raise_http(exc)
    return service.public(session)


@router.post("/{session_id}/pause", response_model=SessionPublic)
async def pause_session(session_id: RowId, request: Request, db: DbSession, user: SessionRunner,
                        settings: SettingsDep) -> SessionPublic:
    return await _control(session_id, request, db, user, settings,
                          RuntimeRequest(op="pause", session_id=str(session_id), reason=f"paused by {user.username}"))


@router.post("/{session_id}/resume", response_model=SessionPublic)
async def resume_session(session_id: RowId, request: Request, db: DbSession, user: SessionRunner,
                         settings: SettingsDep) -> SessionPublic:
    return await _control(session_id, request, db, user, settings,
                          RuntimeRequest(op="resume", session_id=str(session_id)))


@router.put("/{session_id}/mode", response_model=SessionPublic)
async def set_mode(session_id: RowId, body: ModeChange, request: Request, db: DbSession, user: SessionRunner,
                   settings: SettingsDep) -> SessionPublic:
    """Force an assistance mode, or give it back to the law with ``auto``; stiffness is ramped, never stepped."""
    return await _control(session_id, request, db, user, settings,
                          RuntimeRequest(op="set_mode", session_id=str(session_id), mode=body.mode))


@router.patch("/{session_id}/params", response_model=SessionPublic)
async def change_params(session_id: RowId, body: dict[str, Any], request: Request, db: DbSession,
                        user: SessionRunner, settings: SettingsDep) -> SessionPublic:
    """Change parameters of the running law (validated here against the schema and again by the runtime)."""
    return await _control(session_id, request, db, user, settings,
                          RuntimeRequest(op="set_params", session_id=str(session_id), params=body))


@router.post("/{session_id}/estop", response_model=SessionPublic)
async def estop(session_id: RowId, request: Request, db: DbSession, user: CurrentUser,
                settings: SettingsDep) -> SessionPublic:
    """E-stop: anyone signed in may press it; the runtime latches the device's stop before anything else."""
    return await _control(session_id, request, db, user, settings,
                          RuntimeRequest(op="estop", session_id=str(session_id), reason=f"E-stop by {user.username}"))


@router.get("/{session_id}/safety", response_model=SafetyState)
def get_safety(session_id: RowId, request: Request, db: DbSession, _user: CurrentUser) -> SafetyState:
    """The device's status and the runtime's supervisor counts now (the live page polls it)."""
    session = _get(db, session_id)
    return service.safety(bus_of(request), session, timeout=1.0)


@router.get("/{session_id}/telemetry", response_model=Telemetry)
def get_telemetry(session_id: RowId, db: DbSession, _user: CurrentUser, start: float | None = None,
                  end: float | None = None,
                  max_points: Annotated[int, Query(ge=2, le=200_000)] = 5000) -> Telemetry:
    _get(db, session_id)
    t, series, decimated = telemetry.load_decimated(db, session_id, start, end, max_points)
    t_list, series_lists = telemetry.as_json_lists(t, series)
    return Telemetry(t=t_list, series=series_lists, decimated=decimated)


@router.get("/{session_id}/summary", response_model=dict[str, Any],
            responses={409: {"description": "The session has not ended yet"}})
def get_summary(session_id: RowId, db: DbSession, _user: CurrentUser) -> dict[str, Any]:
    """The session's numbers, computed when it ends (the TPI paper's Table I per session; keys and units:
    ``controllers.simulate.summary``)."""
    session = _get(db, session_id)
    if session.summary is None:
        raise HTTPException(status.HTTP_409_CONFLICT, f"Session {session_id} is {session.status}: its summary is "
                                                      f"computed when it ends")
    return session.summary


@router.get("/{session_id}/export.csv", response_class=StreamingResponse,
            responses={200: {"content": {"text/csv": {}}, "description": "The canonical recording (docs/recording-format.md)"}})
def export_csv(session_id: RowId, request: Request, db: DbSession, user: CurrentUser) -> StreamingResponse:
    """Every recorded sample in the canonical recording columns, streamed chunk by chunk (a long session is
    never held in memory whole). Who exported it is audited (``session.export``)."""
    session = _get(db, session_id)
    record(db, user, "session.export", "session", session.id, None, {"format": "csv"})
    db.commit()
    controller = session.controller
    metadata = {"session": session.id, "patient": session.patient.code, "device": session.device_id,
                "status": session.status, "supervision": session.supervision, "task": session.task,
                "params": session.params,
                "started_at": session.started_at.isoformat() if session.started_at else "",
                "stopped_at": session.stopped_at.isoformat() if session.stopped_at else ""}
    sessionmaker = request.app.state.sessionmaker

    def rows() -> Iterator[str]:
        buffer = io.StringIO()
        write_preamble(buffer, controller, metadata)
        with sessionmaker() as chunk_db:  # its own: the request's session is closed before streaming ends
            for t, series in telemetry.iter_chunks(chunk_db, session_id):
                write_rows(buffer, controller, t, series)
                yield buffer.getvalue()
                buffer.seek(0)
                buffer.truncate()
        yield buffer.getvalue()

    filename = f"session-{session.id}-{session.patient.code}.csv"
    return StreamingResponse(rows(), media_type="text/csv; charset=utf-8",
                             headers={"Content-Disposition": f'attachment; filename="{filename}"'})


@router.get("/{session_id}/events", response_model=list[EventPublic])
def get_events(session_id: RowId, db: DbSession, _user: CurrentUser) -> list[EventPublic]:
    _get(db, session_id)
    rows = db.scalars(select(SessionEvent).where(SessionEvent.session_id == session_id).order_by(SessionEvent.seq))
    return [EventPublic.model_validate(row) for row in rows]


@router.get("/{session_id}/viewer", response_model=ViewerLink)
def get_viewer(session_id: RowId, request: Request, db: DbSession, user: CurrentUser,
               settings: SettingsDep) -> ViewerLink:
    _get(db, session_id)
    key = new_viewer_key()
    return ViewerLink(url=viewer_url(request, create_ticket(settings.secret_key, user.id, session_id, key)), viewer=key)


@router.put("/{session_id}/viewer/replay", response_model=ReplayFrame,
            responses={404: {"description": "Unknown session, or no viewer of it with this key connected (none "
                                            "ever is on a server run without the 3D viewer)"},
                       409: {"description": "The session is live, or has no recorded telemetry"}})
def replay_viewer(session_id: RowId, body: ReplaySeek, request: Request, db: DbSession,
                  user: CurrentUser) -> ReplayFrame:
    """Move an ended session's 3D view (the viewer with this key, opened by this user) to the recorded state
    at ``t``: the arm, its reference, stiffness and mode at that sample and the hand's trail up to it."""
    _get(db, session_id)
    viewer = getattr(request.app.state, "viewer", None)
    if viewer is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "This server runs without the 3D viewer: no 3D view is "
                                                       "connected to it")
    try:
        t, duration, sample = viewer.seek(str(session_id), body.viewer, str(user.id), body.t)
    except ViewerError as exc:
        raise HTTPException(exc.status_code, exc.detail) from None
    return ReplayFrame(t=t, duration=duration,
                       values={k: (v if math.isfinite(v) else None) for k, v in sample.items()})


@router.websocket("/{session_id}/live")
async def live(websocket: WebSocket, session_id: RowId, token: str = "", max_rate_hz: float | None = None) -> None:
    """Telemetry batches, events and status of one session as JSON text messages (see docs/bus-protocol.md).

    ``max_rate_hz`` (1 … 10,000): telemetry min/max-decimated to that many samples per second (for plots
    on a slow link; peaks are kept); without it every sample is sent."""
    if max_rate_hz is not None and not 1 <= max_rate_hz <= 10_000:
        await websocket.close(code=4422, reason=f"max_rate_hz must be between 1 and 10000, not {max_rate_hz:g}")
        return
    with websocket.app.state.sessionmaker() as db:
        if not await signed_in(websocket, db, token):
            return
        session = db.get(TherapySession, session_id)
        if session is None:
            await websocket.close(code=4404, reason=f"Session {session_id} not found")
            return
        current = session.status
    await relay(websocket, websocket.app.state.live, str(session_id), {"type": "status", "status": current},
                max_rate_hz)
