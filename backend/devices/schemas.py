"""REST schemas of devices: the clinic's register merged with what the bus reports (the one place)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from backend.limits import Text
from devices.protocol.keys import ID_PATTERN as DEVICE_ID  # a device id is a key chunk on the bus

KIND = r"^[a-z][a-z0-9_]*$"


class DeviceRegister(BaseModel):
    model_config = ConfigDict(extra="forbid")

    device_id: str = Field(min_length=1, max_length=64, pattern=DEVICE_ID, description="its id on the bus")
    kind: str = Field(min_length=1, max_length=32, pattern=KIND, description="pvsed, end_effector, cable_arm, …")
    name: Text = Field("", max_length=200)
    location: Text = Field("", max_length=200)
    serial_number: Text = Field("", max_length=100)
    notes: Text = Field("", max_length=5000)


class DeviceUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Text | None = Field(None, max_length=200)
    location: Text | None = Field(None, max_length=200)
    serial_number: Text | None = Field(None, max_length=100)
    notes: Text | None = Field(None, max_length=5000)
    retired: bool | None = Field(None, description="a retired device is kept on record but cannot start sessions")

    @model_validator(mode="after")
    def _no_nulls(self) -> "DeviceUpdate":
        nulls = sorted(name for name in self.model_fields_set if getattr(self, name) is None)
        if nulls:
            raise ValueError(f"{', '.join(nulls)} may not be null")
        return self


class DevicePublic(BaseModel):
    device_id: str
    kind: str  # the register's, else what the device reports
    registered: bool
    name: str
    location: str
    serial_number: str
    notes: str
    retired: bool
    online: bool
    status: str  # offline, unknown, inactive, active, protective_stop, estop
    runtime_online: bool
    info: dict[str, Any] | None  # the device's own DeviceInfo (devices.protocol), while it is on the bus
