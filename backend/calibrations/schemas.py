"""Request and response bodies of ``/api/v1/patients/{id}/calibrations``."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from backend.limits import Text


class CalibrationCreate(BaseModel):
    device_id: Text = Field(min_length=1, max_length=64)
    duration_s: float = Field(5.0, gt=0.0, le=60.0, description="Length of the maximum-contraction trial, s")


class CalibrationOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    patient_id: int
    device_id: str
    channels: list[str]
    duration_s: float
    status: str = Field(description="running, done (mvc_mV set) or failed (error says why)")
    mvc_mV: list[float] | None = Field(description="Per channel, in the order of `channels` (mV)")
    error: str
    created_at: datetime
    finished_at: datetime | None
