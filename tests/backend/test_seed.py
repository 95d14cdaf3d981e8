from __future__ import annotations

import stat
from pathlib import Path

from sqlalchemy import func, select

from backend.db import AuditLog, Patient, User
from backend.db.models import Device
from backend.seed import demo_banner, ensure_demo_password, seed_demo
from backend.settings import Settings


def _counts(db) -> tuple[int, int, int, int]:
    return tuple(db.scalar(select(func.count()).select_from(m))  # type: ignore[return-value]
                 for m in (User, Patient, Device, AuditLog))


def test_seed_is_idempotent(db_session) -> None:
    assert seed_demo(db_session, "first-password") is True
    users = {u.username: u.role for u in db_session.scalars(select(User))}
    assert users == {"admin": "admin", "clinician": "clinician", "therapist": "therapist"}
    patients = {p.code: p for p in db_session.scalars(select(Patient))}
    assert set(patients) == {"P-0001", "P-0002"}
    assert patients["P-0001"].affected_side == "left" and patients["P-0002"].affected_side == "right"
    for p in patients.values():
        assert 1.4 < p.height_m < 2.0 and 40 < p.mass_kg < 120 and 0.35 < p.forearm_length_m < 0.55
        assert p.rom_min_rad is not None and p.rom_max_rad is not None and p.rom_min_rad < p.rom_max_rad
    before = _counts(db_session)
    assert before == (3, 2, 3, 8)  # every seeded record is in the audit log
    assert seed_demo(db_session, "second-password") is False
    assert _counts(db_session) == before


def test_demo_password_from_the_environment_wins(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, demo_password="from-env-123")
    assert ensure_demo_password(settings) == ("from-env-123", False)
    assert not (tmp_path / "demo-password.txt").exists()


def test_generated_demo_password_is_kept_private_and_reused(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "new-folder", demo_password="")
    password, generated = ensure_demo_password(settings)
    assert generated and len(password) >= 12
    path = tmp_path / "new-folder" / "demo-password.txt"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert ensure_demo_password(settings) == (password, False)
    assert password in demo_banner(settings, password) and "admin / clinician / therapist" in demo_banner(
        settings, password
    )
