"""REST schemas of therapy sessions (the one place that defines them)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field, model_validator

from backend.db.models import SESSION_STATUSES
from backend.limits import Offset, RowId, Text

SessionStatus = Literal[SESSION_STATUSES]  # type: ignore[valid-type]


class SessionCreate(BaseModel):
    patient_id: RowId
    device_id: Text = Field(min_length=1, max_length=64)
    controller: Text = Field(min_length=1, max_length=64)
    params: dict[str, Any] = Field(default_factory=dict, description="With a preset: the values that differ "
                                                                     "from the preset version's")
    preset_id: RowId | None = Field(None, description="Start from this preset of the patient (its newest version)")
    preset_version_id: RowId | None = Field(None, description="Start from this version of a preset of the patient")
    task: Text = Field("", max_length=500, description="what the patient is asked to do, in the clinic's words "
                                                     "(e.g. \"elbow flexion-extension with the healthy arm leading, "
                                                     "20 repetitions\")")
    supervision: Literal["local", "remote"] = Field(
        "remote", description="local: a therapist is at the device; remote: steered from the dashboard only "
                              "(the session pauses when the backend is gone for 5 s; docs/safety.md)")

    @model_validator(mode="after")
    def _one_preset(self) -> "SessionCreate":
        if self.preset_id is not None and self.preset_version_id is not None:
            raise ValueError("give preset_id (its newest version) or preset_version_id, not both")
        return self


class SessionFilter(BaseModel):
    """The session list's query: filters (each one left out matches every session) and the page."""

    model_config = ConfigDict(extra="forbid")

    patient_id: RowId | None = None
    device_id: Text | None = Field(None, max_length=64)
    controller: Text | None = Field(None, max_length=64)
    status: list[SessionStatus] = Field(default_factory=list, description="one or more (repeat the parameter)")
    created_from: AwareDatetime | None = Field(None, description="created at or after (ISO 8601 with zone)")
    created_to: AwareDatetime | None = Field(None, description="created before (ISO 8601 with zone)")
    offset: Offset = 0
    limit: int = Field(50, ge=1, le=500)


class ModeChange(BaseModel):
    mode: Literal["auto", "patient_in_charge", "cooperation", "robot_in_charge"]


class SessionPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    patient_id: int
    patient_code: str
    device_id: str
    controller: str
    params: dict[str, Any]
    status: SessionStatus
    supervision: str
    task: str
    preset_version_id: int | None = Field(description="The preset version the session started from, if any")
    preset_id: int | None
    preset_version: int | None = Field(description="That version's number within its preset")
    created_at: datetime
    started_at: datetime | None
    stopped_at: datetime | None
    sample_count: int
    fault_reason: str


class SessionList(BaseModel):
    items: list[SessionPublic]
    total: int


class Telemetry(BaseModel):
    """Recorded samples: ``t`` in s (device clock) and one list per recording column (SI; null = no value)."""

    t: list[float]
    series: dict[str, list[float | None]]
    decimated: bool = False


class EventPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    seq: int
    t: float | None
    wall_time: float
    kind: str
    message: str
    data: dict[str, Any]


class ViewerLink(BaseModel):
    url: str
    viewer: str = Field(description="This page's viewer key: the replay slider of an ended session moves this "
                                    "viewer's scene with it (PUT …/viewer/replay)")


class ReplaySeek(BaseModel):
    viewer: Text = Field(min_length=1, max_length=64, description="The key GET …/viewer returned with the URL")
    t: float = Field(ge=0, le=1e7, description="Time from the recording's first sample (s); past the end "
                                               "shows the last sample")


class ReplayFrame(BaseModel):
    t: float = Field(description="Time of the sample the viewer now shows, from the recording's first sample (s)")
    duration: float = Field(description="Time of the recording's last sample (s)")
    values: dict[str, float | None] = Field(description="That sample's columns (docs/recording-format.md); "
                                                        "null where not recorded")


class SafetyState(BaseModel):
    """What keeps a running session safe, now: the device's own status (from its state stream), and its
    runtime's supervisor counts (asked of the runtime; ``runtime_answered`` false when it did not answer)."""

    device_online: bool
    device_status: str = Field(description="offline, unknown, inactive, active, protective_stop or estop")
    device_reason: str = Field(description="Why the device is stopped, when it is")
    runtime_online: bool
    runtime_answered: bool
    runtime_state: str = Field(description="The runtime's state for this session (running, paused, …); "
                                           "empty when it runs another session or did not answer")
    backend_online: bool | None = Field(description="Whether the runtime sees the backend on the bus")
    supervision: str
    rate_limited: int = Field(description="Control ticks whose stiffness or torque the supervisor slew-limited")
    saturated: int = Field(description="Control ticks whose set-points were held at the device's limits")
    states_missed: int = Field(description="Device states of this session that never reached the runtime")
    fault: str
