"""Named virtual-patient profiles, selectable from the CLI (``--patient``).

All share the default subject (70 kg, 0.41 m forearm-and-hand) and the default curl task. The numbers are
our choice, graded so that each step up in impairment needs clearly more assistance (none are fitted to
patient data):

| profile  | impairment | delay | tremor        | spasticity            | fatigue rate (1/s @ 100 %) |
|----------|------------|-------|---------------|-----------------------|----------------------------|
| healthy  | 0.0        | 0.05 s| —             | —                     | 0                          |
| mild     | 0.25       | 0.10 s| 0.2 N·m, 5 Hz | 0.3 N·m·s/rad > 0.3 rad/s | 0.002                  |
| moderate | 0.5        | 0.20 s| 0.5 N·m, 5 Hz | 0.8 N·m·s/rad > 0.2 rad/s | 0.004                  |
| severe   | 0.8        | 0.30 s| 1.0 N·m, 4.5 Hz | 2.0 N·m·s/rad > 0.1 rad/s | 0.008                |

Recovery rate 1/600 s⁻¹ and fatigue floor 0.3 for all. Tremor torques act on J_j = 0.53 kg·m², so 1 N·m at
4.5 Hz moves the link only ≈ 0.1° peak — of the order of the IMU noise.
"""

from __future__ import annotations

from dataclasses import replace

from devices.sim.pvsed.patient import AffectedArm, CurlTask, HealthyArm, PatientParams, Subject

PROFILES: dict[str, AffectedArm] = {
    "healthy": AffectedArm(impairment=0.0, delay_s=0.05),
    "mild": AffectedArm(impairment=0.25, delay_s=0.10, tremor_amplitude=0.2, tremor_frequency_hz=5.0,
                        spasticity=0.3, spasticity_threshold=0.3, fatigue_rate=0.002),
    "moderate": AffectedArm(impairment=0.5, delay_s=0.20, tremor_amplitude=0.5, tremor_frequency_hz=5.0,
                            spasticity=0.8, spasticity_threshold=0.2, fatigue_rate=0.004),
    "severe": AffectedArm(impairment=0.8, delay_s=0.30, tremor_amplitude=1.0, tremor_frequency_hz=4.5,
                          spasticity=2.0, spasticity_threshold=0.1, fatigue_rate=0.008),
}


def patient_params(profile: str = "moderate", load_kg: float = 0.0, subject: Subject | None = None,
                   task: CurlTask | None = None, **affected_overrides) -> PatientParams:
    """Patient parameters of a named profile with a dumbbell of ``load_kg`` in the healthy hand."""
    if profile not in PROFILES:
        raise ValueError(f"unknown patient profile {profile!r}; choose one of {', '.join(PROFILES)}")
    if load_kg < 0:
        raise ValueError("load_kg must be ≥ 0")
    affected = replace(PROFILES[profile], **affected_overrides)
    return PatientParams(subject=subject or Subject(), task=task or CurlTask(),
                         healthy=HealthyArm(load_kg=load_kg), affected=affected)
