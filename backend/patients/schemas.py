"""Patient records as the API reads and writes them (SI units: m, kg, rad)."""

from __future__ import annotations

import math
from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator

from backend.limits import NulFree

Side = Literal["left", "right"]
Code = Annotated[
    str, StringConstraints(strip_whitespace=True, min_length=1, max_length=32, pattern=r"^[A-Za-z0-9][A-Za-z0-9_-]*$")
]
Name = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=200), NulFree]
BirthYear = Annotated[int, Field(ge=1900, le=2100)]
Height = Annotated[float, Field(ge=0.5, le=2.5, description="Body height, m")]
Mass = Annotated[float, Field(ge=10, le=300, description="Body mass, kg")]
Forearm = Annotated[float, Field(ge=0.2, le=0.7, description="Forearm-and-hand length (elbow to fingertip), m")]
Angle = Annotated[float, Field(ge=-math.pi, le=math.pi, description="Joint angle, rad")]
Notes = Annotated[str, Field(max_length=10_000), NulFree]


def check_rom(rom_min: float | None, rom_max: float | None) -> None:
    if rom_min is not None and rom_max is not None and rom_min >= rom_max:
        raise ValueError(f"rom_min_rad ({rom_min}) must be less than rom_max_rad ({rom_max})")


class PatientCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    code: Code = Field(description='Pseudonymous code, e.g. "P-0001"')
    full_name: Name
    birth_year: BirthYear | None = None
    height_m: Height
    mass_kg: Mass
    forearm_length_m: Forearm
    affected_side: Side
    rom_min_rad: Angle | None = None
    rom_max_rad: Angle | None = None
    notes: Notes = ""

    @model_validator(mode="after")
    def _rom_order(self) -> "PatientCreate":
        check_rom(self.rom_min_rad, self.rom_max_rad)
        return self


NULLABLE_FIELDS = frozenset({"birth_year", "rom_min_rad", "rom_max_rad"})


class PatientUpdate(BaseModel):
    """Only the fields sent change. ``birth_year`` and the ROM limits may be set to null to clear them."""

    model_config = ConfigDict(extra="forbid")

    code: Code | None = None
    full_name: Name | None = None
    birth_year: BirthYear | None = None
    height_m: Height | None = None
    mass_kg: Mass | None = None
    forearm_length_m: Forearm | None = None
    affected_side: Side | None = None
    rom_min_rad: Angle | None = None
    rom_max_rad: Angle | None = None
    notes: Notes | None = None
    archived: bool | None = None

    @model_validator(mode="after")
    def _no_nulls(self) -> "PatientUpdate":
        nulls = sorted(f for f in self.model_fields_set - NULLABLE_FIELDS if getattr(self, f) is None)
        if nulls:
            raise ValueError(f"{', '.join(nulls)} may not be null")
        return self

    def changes(self) -> dict[str, object]:
        return self.model_dump(exclude_unset=True)


class PatientOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    code: str
    full_name: str
    birth_year: int | None
    height_m: float
    mass_kg: float
    forearm_length_m: float
    affected_side: Side
    rom_min_rad: float | None
    rom_max_rad: float | None
    notes: str
    archived: bool
    created_at: datetime
    updated_at: datetime


class PatientPage(BaseModel):
    items: list[PatientOut]
    total: int


EndedStatus = Literal["stopped", "faulted", "interrupted"]


class ProgressSummary(BaseModel):
    """The numbers of a session's summary that the progress charts plot, as ``controllers.simulate.summary``
    computes them (SI; lists per joint in joint order, or per task axis x, y; null: not measured)."""

    mean_abs_error: list[float | None] = Field(description="Mean |q_ref − q| per joint, rad")
    mean_abs_error_xy: list[float | None] | None = Field(
        description="Mean handle error |x_ref − x|, |y_ref − y|, m (2-DOF devices; null on the 1-DOF elbow)")
    mean_stiffness: list[float | None] = Field(description="Mean applied stiffness K per joint or axis, in "
                                                           "stiffness_unit")
    mean_stiffness_ref: list[float | None] = Field(description="Mean reference stiffness K_d per joint or axis, "
                                                               "in stiffness_unit")
    patient_in_charge_share: float | None = Field(description="Share of the session in patient-in-charge, 0…1")
    range_of_motion: list[float | None] = Field(description="max q − min q per joint, rad")


class ProgressSession(BaseModel):
    """One ended session of the patient on the progress charts."""

    id: int
    started_at: datetime = Field(description="When it started (when it was created, for a session never started)")
    stopped_at: datetime | None
    duration_s: float | None = Field(description="From start to stop, s (else the recording's length)")
    status: EndedStatus
    controller: str
    device_id: str
    stiffness_unit: str = Field(description="Unit of the controller's stiffness columns (devices.protocol.columns)")
    summary: ProgressSummary | None = Field(description="null: no summary was computed for this session")


class PatientProgress(BaseModel):
    """The patient's ended sessions, oldest first: the newest ``limit`` after skipping the ``offset`` newest."""

    patient_id: int
    items: list[ProgressSession]
    total: int = Field(description="Every ended session of the patient")
