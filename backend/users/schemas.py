from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from backend.limits import Text

Role = Literal["admin", "clinician", "therapist"]


class UserPublic(BaseModel):
    """What ``/auth/me`` answers, and how other resources show a user."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    username: str
    full_name: str
    role: Role


class UserOut(UserPublic):
    """The administrator's view of an account."""

    is_active: bool
    created_at: datetime
    locked_until: datetime | None  # set while failed sign-ins lock the account (POST …/unlock lifts it)


class UserCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    username: str = Field(min_length=2, max_length=64, pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
    full_name: Text = Field(default="", max_length=200)
    role: Role
    password: str = Field(min_length=8, max_length=256)


class UserUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    full_name: Text | None = Field(default=None, max_length=200)
    role: Role | None = None
    is_active: bool | None = None
    password: str | None = Field(default=None, min_length=8, max_length=256)

    @model_validator(mode="after")
    def _no_nulls(self) -> "UserUpdate":
        nulls = [name for name in self.model_fields_set if getattr(self, name) is None]
        if nulls:
            raise ValueError(f"{', '.join(sorted(nulls))} may not be null")
        return self


class UserPage(BaseModel):
    items: list[UserOut]
    total: int
