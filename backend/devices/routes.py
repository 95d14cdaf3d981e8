"""``/api/v1/devices``: the clinic's registered devices merged with those on the bus (Zenoh liveliness), with
their info and status. Admins register, edit and retire devices; anyone signed in reads and may reset a
latched stop."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Request, status

from backend.audit.service import record
from backend.bus import RuntimeUnavailable
from backend.db.models import User
from backend.deps import AdminUser, CurrentUser, DbSession, bus_of, require_roles
from backend.devices import service
from backend.devices.schemas import DevicePublic, DeviceRegister, DeviceUpdate
from backend.limits import Text
from devices.protocol import RuntimeRequest

router = APIRouter(prefix="/devices", tags=["devices"])
DevicePath = Annotated[Text, Path(max_length=64)]
DeviceOperator = Annotated[User, Depends(require_roles("admin", "clinician", "therapist"))]


def _bus_devices(request: Request) -> dict:
    bus = getattr(request.app.state, "bus", None)
    return {} if bus is None else bus.devices


async def _fetch_missing_info(request: Request, device_ids: list[str]) -> None:
    bus = getattr(request.app.state, "bus", None)
    if bus is not None:
        await asyncio.gather(*(asyncio.to_thread(bus.device_info, device_id, 1.0) for device_id in device_ids))


@router.get("", response_model=list[DevicePublic])
async def list_devices(request: Request, db: DbSession, _user: CurrentUser,
                       include_retired: bool = False) -> list[DevicePublic]:
    """Every registered device (online or not) and every device on the bus (registered or not), by id."""
    on_bus = _bus_devices(request)
    register = service.registered(db)
    await _fetch_missing_info(request, [e.device_id for e in on_bus.values() if e.online and e.info is None])
    devices = [service.public(device_id, register.get(device_id), on_bus.get(device_id))
               for device_id in sorted(set(register) | set(on_bus))]
    return [d for d in devices if include_retired or not d.retired]


@router.post("", response_model=DevicePublic, status_code=status.HTTP_201_CREATED,
             responses={409: {"description": "Device id already registered"}})
def register_device(body: DeviceRegister, request: Request, db: DbSession, admin: AdminUser) -> DevicePublic:
    try:
        device = service.register(db, body, admin)
    except service.DeviceIdTaken as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return service.public(device.device_id, device, _bus_devices(request).get(device.device_id))


@router.get("/{device_id}", response_model=DevicePublic, responses={404: {"description": "Unknown device"}})
async def get_device(device_id: DevicePath, request: Request, db: DbSession, _user: CurrentUser) -> DevicePublic:
    entry = _bus_devices(request).get(device_id)
    device = service.get_registered(db, device_id)
    if entry is None and device is None:
        raise HTTPException(404, f"Device {device_id} is not known: it is not registered and no device node with "
                                 f"that id has joined the bus")
    if entry is not None and entry.online and entry.info is None:
        await _fetch_missing_info(request, [device_id])
    return service.public(device_id, device, entry)


@router.patch("/{device_id}", response_model=DevicePublic,
              responses={404: {"description": "Not registered"}})
def update_device(device_id: DevicePath, body: DeviceUpdate, request: Request, db: DbSession,
                  admin: AdminUser) -> DevicePublic:
    """Edit a registered device's record, or retire it (``retired: true``) / bring it back."""
    device = service.get_registered(db, device_id)
    if device is None:
        raise HTTPException(404, f"Device {device_id} is not registered; register it first (POST /api/v1/devices)")
    device = service.update(db, device, body, admin)
    return service.public(device_id, device, _bus_devices(request).get(device_id))


@router.post("/{device_id}/reset", response_model=DevicePublic,
             responses={409: {"description": "A session is running, or the runtime refused"},
                        504: {"description": "Runtime silent"}})
async def reset_device(device_id: DevicePath, request: Request, db: DbSession, user: DeviceOperator) -> DevicePublic:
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
    record(db, user, "device.reset", "device", device_id, {"status": entry.status}, {"status": "reset"})
    db.commit()
    return service.public(device_id, service.get_registered(db, device_id), entry)
