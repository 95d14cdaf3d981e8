"""The demo clinic: three accounts (admin, clinician, therapist) sharing one password, two patients and the
three simulated devices ``make run`` starts, registered.

``python -m backend.seed`` migrates the configured database, seeds it if it has no users, and prints the
sign-in details. The app does the same at start-up when ``REHAB_DEMO_CLINIC`` is on (the default).
"""

from __future__ import annotations

import os
import secrets
import sys
from pathlib import Path

from sqlalchemy.orm import Session

from backend.devices.schemas import DeviceRegister
from backend.devices.service import get_registered, register
from backend.patients.schemas import PatientCreate
from backend.patients.service import create_patient, get_by_code
from backend.settings import Settings
from backend.users.service import count_users, create_user

DEMO_USERS: tuple[tuple[str, str, str], ...] = (
    ("admin", "admin", "Clinic Administrator"),
    ("clinician", "clinician", "Dr. Clara Jensen"),
    ("therapist", "therapist", "Tomas Berg"),
)

DEMO_PATIENTS: tuple[PatientCreate, ...] = (
    PatientCreate(
        code="P-0001",
        full_name="Demo Patient Anna",
        birth_year=1961,
        height_m=1.66,
        mass_kg=63.0,
        forearm_length_m=0.43,
        affected_side="left",
        rom_min_rad=0.17,  # ≈ 10° elbow flexion
        rom_max_rad=2.27,  # ≈ 130°
        notes="Demo record. Mild left hemiparesis 8 months after an ischaemic stroke; good voluntary sEMG.",
    ),
    PatientCreate(
        code="P-0002",
        full_name="Demo Patient Bruno",
        birth_year=1954,
        height_m=1.79,
        mass_kg=84.0,
        forearm_length_m=0.48,
        affected_side="right",
        rom_min_rad=0.35,  # ≈ 20°
        rom_max_rad=1.75,  # ≈ 100°
        notes="Demo record. Moderate right hemiparesis 3 months after a stroke; weak biceps activation, "
        "mild flexor spasticity.",
    ),
)

DEMO_DEVICES: tuple[DeviceRegister, ...] = (
    DeviceRegister(device_id="pvsed-1", kind="pvsed", name="Elbow exoskeleton (simulated)", location="Gym, bay 1",
                   serial_number="SIM-PVSED-1", notes="The simulator `make run` starts; pneumatic variable stiffness."),
    DeviceRegister(device_id="end-effector-1", kind="end_effector", name="Planar end-effector robot (simulated)",
                   location="Gym, bay 2", serial_number="SIM-EE-1", notes="The simulator `make run` starts."),
    DeviceRegister(device_id="cable-arm-1", kind="cable_arm", name="Cable-driven arm (simulated)",
                   location="Gym, bay 3", serial_number="SIM-CABLE-1", notes="The simulator `make run` starts."),
)

DEMO_PASSWORD_FILE = "demo-password.txt"


def seed_demo(db: Session, password: str) -> bool:
    """Create the demo accounts (all with ``password``) and patients if there are no users yet.

    Returns True if it seeded, False if the database already had users (it is then left untouched).
    """
    if count_users(db) > 0:
        return False
    for username, role, full_name in DEMO_USERS:
        create_user(db, username=username, password=password, role=role, full_name=full_name, commit=False)
    for patient in DEMO_PATIENTS:
        if get_by_code(db, patient.code) is None:
            create_patient(db, patient, None, commit=False)
    for device in DEMO_DEVICES:
        if get_registered(db, device.device_id) is None:
            register(db, device, None, commit=False)
    db.commit()  # accounts, patients, devices and their audit rows together
    return True


def ensure_demo_password(settings: Settings) -> tuple[str, bool]:
    """The demo password: ``REHAB_DEMO_PASSWORD`` if set, else the one kept in ``data_dir/demo-password.txt``.

    When neither exists, a new random one is generated and written there (mode 0600), so later runs use and
    print the same password. Returns ``(password, generated_now)``.
    """
    if settings.demo_password:
        return settings.demo_password, False
    path = Path(settings.data_dir) / DEMO_PASSWORD_FILE
    if path.is_file():
        stored = path.read_text(encoding="utf-8").strip()
        if stored:
            return stored, False
    path.parent.mkdir(parents=True, exist_ok=True)
    password = secrets.token_urlsafe(12)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    except OSError as exc:
        raise RuntimeError(f"cannot write the demo password to {path}: {exc}") from exc
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(password + "\n")
    os.chmod(path, 0o600)
    return password, True


def demo_banner(settings: Settings, password: str) -> str:
    where = "REHAB_DEMO_PASSWORD" if settings.demo_password else str(Path(settings.data_dir) / DEMO_PASSWORD_FILE)
    users = " / ".join(u for u, _, _ in DEMO_USERS)
    return f"Demo clinic: sign in as {users} with password {password}  (kept in {where})"


def main() -> int:
    from backend.db import create_db_engine, create_session_factory
    from backend.db.migrate import upgrade_head

    settings = Settings()
    upgrade_head(settings.sqlalchemy_url)
    password, _ = ensure_demo_password(settings)
    engine = create_db_engine(settings.sqlalchemy_url)
    try:
        with create_session_factory(engine)() as db:
            seeded = seed_demo(db, password)
    finally:
        engine.dispose()
    print("Seeded the demo clinic." if seeded else "The database already has users; nothing seeded.")
    print(demo_banner(settings, password))
    return 0


if __name__ == "__main__":
    sys.exit(main())
