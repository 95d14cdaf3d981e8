"""``/api/v1/devices``: the devices present on the bus (Zenoh liveliness), with their info and status."""

from __future__ import annotations

import asyncio
from typing import Annotated, Any

import msgspec
from fastapi import APIRouter, Depends, HTTPException, Request
from pydantic import BaseModel

from backend.audit.service import record
from backend.bus import RuntimeUnavailable
from backend.db.models import User
from backend.deps import CurrentUser, bus_of, require_roles
from devices.protocol import RuntimeRequest

router = APIRouter(prefix="/devices", tags=["devices"])
DeviceOperator = Annotated[User, Depends(require_roles("admin", "clinician", "therapist"))]


class DevicePublic(BaseModel):
    device_id: str
    kind: str
    online: bool
    status: str  # offline, unknown, inactive, active, protective_stop, estop
    runtime_online: bool
    info: dict[str, Any] | None


def _public(entry) -> DevicePublic:
    info = msgspec.to_builtins(entry.info) if entry.info is not None else None
    return DevicePublic(device_id=entry.device_id, kind=entry.info.kind if entry.info else "", online=entry.online,
                        status=entry.status, runtime_online=entry.runtime_online, info=info)


@router.get("", response_model=list[DevicePublic])
async def list_devices(request: Request, _user: CurrentUser) -> list[DevicePublic]:
    bridge = bus_of(request)
    entries = sorted(bridge.devices.values(), key=lambda e: e.device_id)
    missing = [e.device_id for e in entries if e.online and e.info is None]
    await asyncio.gather(*(asyncio.to_thread(bridge.device_info, device_id, 1.0) for device_id in missing))
    return [_public(e) for e in entries]


@router.get("/{device_id}", response_model=DevicePublic)
async def get_device(device_id: str, request: Request, _user: CurrentUser) -> DevicePublic:
    bridge = bus_of(request)
    entry = bridge.devices.get(device_id)
    if entry is None:
        raise HTTPException(404, f"Device {device_id} is not known: no device node with that id has joined the bus")
    if entry.online and entry.info is None:
        await asyncio.to_thread(bridge.device_info, device_id, 1.0)
    return _public(entry)


@router.post("/{device_id}/reset", response_model=DevicePublic,
             responses={409: {"description": "A session is running, or the runtime refused"},
                        504: {"description": "Runtime silent"}})
async def reset_device(device_id: str, request: Request, user: DeviceOperator) -> DevicePublic:
    """Leave a latched protective stop or E-stop (after the cause is understood) so a session can start."""
    bridge = bus_of(request)
    entry = bridge.devices.get(device_id)
    if entry is None or not entry.runtime_online:
        raise HTTPException(409, f"No control runtime is running for device {device_id}; it cannot be reset")
    settings = request.app.state.settings
    try:
        reply = await asyncio.to_thread(bridge.runtime_request, device_id,
                                        RuntimeRequest(op="reset", reason=f"reset by {user.username}"),
                                        settings.runtime_timeout_s)
    except RuntimeUnavailable as exc:
        raise HTTPException(504, str(exc)) from None
    if not reply.ok:
        raise HTTPException(409, reply.error)
    with request.app.state.sessionmaker() as db:
        record(db, user, "device.reset", "device", device_id, {"status": entry.status}, {"status": "reset"})
        db.commit()
    return _public(entry)
