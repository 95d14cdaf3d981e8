"""Virtual-patient profiles of the PVSED simulator, selectable from the CLI (``--patient``).

The impairment of each profile is the shared table in ``devices.sim.patient.profiles`` (healthy, mild,
moderate, severe, flaccid); here it becomes the elbow's :class:`AffectedArm`. All profiles share the
default subject (70 kg, 0.41 m forearm-and-hand) and the default curl task. Tremor torques act on
J_j = 0.53 kg·m², so 1 N·m at 4.5 Hz moves the link only ≈ 0.1° peak — of the order of the IMU noise.
"""

from __future__ import annotations

from dataclasses import asdict, replace

from devices.sim.patient import profiles as shared
from devices.sim.pvsed.patient import AffectedArm, CurlTask, HealthyArm, PatientParams, Subject

PROFILES: dict[str, AffectedArm] = {name: AffectedArm(**asdict(imp)) for name, imp in shared.PROFILES.items()}


def patient_params(profile: str = "moderate", load_kg: float = 0.0, subject: Subject | None = None,
                   task: CurlTask | None = None, schedule: str | shared.Schedule | None = None, **affected_overrides) -> PatientParams:
    """Patient parameters of a named profile with a dumbbell of ``load_kg`` in the healthy hand.

    ``schedule`` is a behaviour schedule or the name of one in ``devices.sim.patient.profiles.SCHEDULES``
    (default: active);
    ``affected_overrides`` set any :class:`AffectedArm` field.
    """
    if profile not in PROFILES:
        raise ValueError(f"unknown patient profile {profile!r}; choose one of {', '.join(PROFILES)}")
    if load_kg < 0:
        raise ValueError(f"load_kg = {load_kg} must be ≥ 0")
    unknown = set(affected_overrides) - set(AffectedArm.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown patient parameter(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(AffectedArm.__dataclass_fields__)}")
    if schedule is not None:
        affected_overrides["schedule"] = shared.schedule(schedule) if isinstance(schedule, str) else tuple(schedule)
    affected = replace(PROFILES[profile], **affected_overrides)
    return PatientParams(subject=subject or Subject(), task=task or CurlTask(),
                         healthy=HealthyArm(load_kg=load_kg), affected=affected)
