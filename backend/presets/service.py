"""Presets: create, version, archive (each audited in the same transaction), and the validation of their
parameters against the controller's schema and the device's limits.

The device limits of a preset are those of the controller's device kind: each online device of the kind
that the bus bridge knows (its own ``info``), else the kind's simulator's nominal ``info``
(``devices.sim.kinds.nominal_info``). The check is the runtime's own (``controllers.limits``).
"""

from __future__ import annotations

import asyncio
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, selectinload

from backend.audit.service import record
from backend.bus import BusBridge
from backend.db.models import Patient, Preset, PresetVersion, User
from backend.presets.schemas import PresetCreate, PresetDetail, PresetOut, VersionCreate, VersionOut
from backend.sessions.service import SessionError, validate_params
from controllers.limits import check_device_limits
from controllers.registry import REGISTRY, ParameterError
from devices.protocol import DeviceInfo
from devices.sim.kinds import KINDS, nominal_info

INFO_TIMEOUT_S = 1.0  # an online device whose info is not known yet is asked this long at most


def version_out(version: PresetVersion) -> VersionOut:
    return VersionOut(id=version.id, preset_id=version.preset_id, version=version.version, params=version.params,
                      note=version.note, created_by=version.created_by.username, created_at=version.created_at)


def preset_out(preset: Preset) -> PresetOut:
    return PresetOut(id=preset.id, patient_id=preset.patient_id, name=preset.name, controller=preset.controller,
                     archived=preset.archived, created_by=preset.created_by.username, created_at=preset.created_at,
                     version_count=len(preset.versions), latest=version_out(preset.latest))


def preset_detail(preset: Preset) -> PresetDetail:
    return PresetDetail(**preset_out(preset).model_dump(), versions=[version_out(v) for v in preset.versions])


# --- reading ------------------------------------------------------------------------------------------


def _loaded():
    return (selectinload(Preset.versions).selectinload(PresetVersion.created_by), selectinload(Preset.created_by))


def list_presets(db: Session, patient_id: int, *, controller: str | None = None,
                 include_archived: bool = False) -> list[Preset]:
    query = select(Preset).where(Preset.patient_id == patient_id).options(*_loaded())
    if controller:
        query = query.where(Preset.controller == controller)
    if not include_archived:
        query = query.where(Preset.archived.is_(False))
    return list(db.scalars(query.order_by(Preset.name, Preset.id)))


def get_or_404(db: Session, preset_id: int) -> Preset:
    preset = db.get(Preset, preset_id, options=_loaded())
    if preset is None:
        raise SessionError(404, f"Preset {preset_id} not found")
    return preset


def get_version_or_404(db: Session, preset: Preset, version: int) -> PresetVersion:
    found = next((v for v in preset.versions if v.version == version), None)
    if found is None:
        raise SessionError(404, f"{preset.label} has no version {version} (it has 1 to {preset.latest.version})")
    return found


# --- validation ---------------------------------------------------------------------------------------


async def device_infos(bridge: BusBridge | None, controller: str) -> list[DeviceInfo]:
    """The infos a preset of ``controller`` must fit: per device kind of the law, the online devices of that
    kind on the bus, else the kind's nominal info (a kind without a simulator and no device: none)."""
    spec = REGISTRY.get(controller)
    if spec is None:
        return []
    online: list[DeviceInfo] = []
    if bridge is not None:
        entries = [e for e in bridge.devices.values() if e.online]
        missing = [e.device_id for e in entries if e.info is None]
        await asyncio.gather(*(asyncio.to_thread(bridge.device_info, d, INFO_TIMEOUT_S) for d in missing))
        online = [e.info for e in sorted(entries, key=lambda e: e.device_id) if e.online and e.info is not None]
    infos: list[DeviceInfo] = []
    for kind in spec.device_kinds:
        of_kind = [info for info in online if info.kind == kind]
        if not of_kind and kind in KINDS:  # built once per kind (a simulator model: not on the event loop)
            of_kind = [await asyncio.to_thread(nominal_info, kind)]
        infos += of_kind
    return infos


def check_params(controller: str, params: dict[str, Any], infos: list[DeviceInfo]) -> None:
    """The schema's check (``SessionError`` 422 naming ``params.<name>`` and the bound), then the device's
    limits of every info, with the same shape."""
    validate_params(controller, params)
    for info in infos:
        try:
            check_device_limits(controller, params, info)
        except ParameterError as exc:
            loc = ["body", "params", exc.parameter] if exc.parameter else ["body", "params"]
            raise SessionError(422, [{"loc": loc, "type": "value_error", "msg": str(exc)}]) from None


# --- changing -----------------------------------------------------------------------------------------


def create(db: Session, patient: Patient, data: PresetCreate, user: User, infos: list[DeviceInfo]) -> Preset:
    check_params(data.controller, data.params, infos)
    taken = db.scalar(select(Preset).where(Preset.patient_id == patient.id, Preset.name == data.name))
    if taken is not None:
        hint = " (archived: restore it, or choose another name)" if taken.archived else ""
        raise SessionError(409, f'Patient {patient.code} already has a preset named "{data.name}"{hint}')
    preset = Preset(patient=patient, name=data.name, controller=data.controller, created_by=user)
    preset.versions.append(PresetVersion(version=1, params=dict(data.params), note=data.note, created_by=user))
    db.add(preset)
    db.flush()
    record(db, user, "preset.create", "preset", preset.id, None,
           {"patient_id": patient.id, "name": data.name, "controller": data.controller, "version": 1,
            "params": data.params, "note": data.note})
    db.commit()
    return preset


def add_version(db: Session, preset: Preset, data: VersionCreate, user: User,
                infos: list[DeviceInfo]) -> PresetVersion:
    if preset.archived:
        raise SessionError(409, f"{preset.label} is archived; restore it before changing its parameters")
    check_params(preset.controller, data.params, infos)
    latest = preset.latest
    version = PresetVersion(version=latest.version + 1, params=dict(data.params), note=data.note, created_by=user)
    preset.versions.append(version)
    record(db, user, "preset.version", "preset", preset.id, {"version": latest.version, "params": latest.params},
           {"version": version.version, "params": data.params, "note": data.note})
    db.commit()
    return version


def set_archived(db: Session, preset: Preset, archived: bool, user: User) -> Preset:
    if preset.archived == archived:
        return preset  # nothing changed: no write, no audit row
    preset.archived = archived
    record(db, user, "preset.archive" if archived else "preset.unarchive", "preset", preset.id,
           {"archived": not archived}, {"archived": archived})
    db.commit()
    return preset
