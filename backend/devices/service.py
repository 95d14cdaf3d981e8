"""The clinic's register of devices, merged with the devices on the bus (Zenoh liveliness)."""

from __future__ import annotations

from typing import Any

import msgspec
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.audit import changes, record
from backend.db.models import Device, User
from backend.devices.schemas import DevicePublic, DeviceRegister, DeviceUpdate

_FIELDS = ("kind", "name", "location", "serial_number", "notes", "retired")


class DeviceIdTaken(ValueError):
    def __init__(self, device_id: str) -> None:
        super().__init__(f"Device {device_id} is already registered")


def registered(db: Session) -> dict[str, Device]:
    return {d.device_id: d for d in db.scalars(select(Device))}


def get_registered(db: Session, device_id: str) -> Device | None:
    return db.scalar(select(Device).where(Device.device_id == device_id))


def _snapshot(device: Device) -> dict[str, Any]:
    return {name: getattr(device, name) for name in _FIELDS}


def register(db: Session, body: DeviceRegister, by: User | None, *, commit: bool = True) -> Device:
    if get_registered(db, body.device_id) is not None:
        raise DeviceIdTaken(body.device_id)
    device = Device(**body.model_dump())
    db.add(device)
    db.flush()
    record(db, by, "device.register", "device", device.device_id, None, _snapshot(device))
    if commit:
        db.commit()
    return device


def update(db: Session, device: Device, body: DeviceUpdate, by: User) -> Device:
    before = _snapshot(device)
    for name, value in body.model_dump(exclude_unset=True).items():
        setattr(device, name, value)
    old, new = changes(before, _snapshot(device))
    if new:
        record(db, by, "device.retire" if new.get("retired") else "device.update", "device", device.device_id,
               old, new)
    db.commit()
    return device


def public(device_id: str, device: Device | None, entry: Any | None) -> DevicePublic:
    """One device as the API shows it: ``device`` its register row (None: not registered), ``entry`` the bus
    bridge's ``DeviceEntry`` (None: never seen on the bus, or no bus)."""
    info = entry.info if entry is not None else None
    return DevicePublic(
        device_id=device_id,
        kind=device.kind if device is not None else (info.kind if info is not None else ""),
        registered=device is not None,
        name=device.name if device is not None else "",
        location=device.location if device is not None else "",
        serial_number=device.serial_number if device is not None else "",
        notes=device.notes if device is not None else "",
        retired=device.retired if device is not None else False,
        online=entry.online if entry is not None else False,
        status=entry.status if entry is not None else "offline",
        runtime_online=entry.runtime_online if entry is not None else False,
        info=msgspec.to_builtins(info) if info is not None else None,
    )
