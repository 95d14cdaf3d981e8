"""Simulator parameters from a patient profile, a behaviour schedule and the kind's own options.

Patient profiles are the shared table (``devices.sim.patient.profiles``: healthy, mild, moderate, severe,
flaccid) as this simulator's :class:`~devices.sim.end_effector.patient.AffectedArm`; ``patient_params``
override any of its fields by name.

Device options (``device_params``, all optional):

| name                        | default        | meaning                                                   |
|-----------------------------|----------------|-----------------------------------------------------------|
| circle_center_m             | (0.0, 0.27)    | task circle centre in the robot frame (m)                 |
| circle_radius_m             | 0.07           | task circle radius (m)                                    |
| circle_period_s             | 8.0            | time for one circle (s)                                   |
| handle_mass_kg              | 0.25           | handle + force sensor at the arm's tip (kg)               |
| force_noise_n               | 0.1            | force sensor noise per axis (N RMS)                       |
| encoder_counts              | 20000          | encoder counts per revolution                             |
| friction_scale              | 1.0            | multiplies the cylinders' static and Coulomb friction     |
| pressure_time_constants_s   | (0.030, 0.020) | pressure lag of the shoulder and elbow cylinders (s)      |
"""

from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any

from devices.sim.end_effector import muscles
from devices.sim.end_effector import patient as pt
from devices.sim.end_effector import plant as pl
from devices.sim.end_effector import pneumatic as pn
from devices.sim.end_effector.sensors import SensorParams
from devices.sim.end_effector.sim import CHANNELS, HANDLE_MASS, SimParams, arm_params_with_patient
from devices.sim.end_effector.task import CircleTask
from devices.sim.patient import profiles as shared
from devices.sim.patient.emg import EmgParams

PROFILES: dict[str, pt.AffectedArm] = {name: pt.AffectedArm(**asdict(imp)) for name, imp in shared.PROFILES.items()}

DEVICE_PARAMS = ("circle_center_m", "circle_radius_m", "circle_period_s", "handle_mass_kg", "force_noise_n",
                 "encoder_counts", "friction_scale", "pressure_time_constants_s")


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        a, b = value
        return float(a), float(b)
    except (TypeError, ValueError):
        raise ValueError(f"device parameter {name} must be a pair of numbers, got {value!r}") from None


def make_params(profile: str = "moderate", schedule: str | shared.Schedule = "active", hum_mV: float = 0.0,
                mains_hz: float = 50.0, device_params: dict[str, Any] | None = None,
                **patient_overrides: Any) -> SimParams:
    """Simulator parameters; unknown profile, schedule, patient or device parameter → ValueError."""
    _check_patient(profile, patient_overrides)
    options = dict(device_params or {})
    unknown = set(options) - set(DEVICE_PARAMS)
    if unknown:
        raise ValueError(f"unknown end_effector device parameter(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(DEVICE_PARAMS)}")
    affected = affected_arm(profile, schedule, **patient_overrides)

    task = CircleTask()
    if "circle_center_m" in options:
        cx, cy = _pair("circle_center_m", options["circle_center_m"])
        task = replace(task, center_x=cx, center_y=cy)
    if "circle_radius_m" in options:
        task = replace(task, radius=float(options["circle_radius_m"]))
    if "circle_period_s" in options:
        task = replace(task, period_s=float(options["circle_period_s"]))

    arm = pl.ArmParams()
    scale = float(options.get("friction_scale", 1.0))
    if scale < 0:
        raise ValueError(f"friction_scale = {scale} must be ≥ 0")
    arm = replace(arm, static_1=arm.static_1 * scale, static_2=arm.static_2 * scale,
                  coulomb_1=arm.coulomb_1 * scale, coulomb_2=arm.coulomb_2 * scale)
    _check_reach(arm, task)
    shoulder, elbow = pn.SHOULDER, pn.ELBOW
    if "pressure_time_constants_s" in options:
        t1, t2 = _pair("pressure_time_constants_s", options["pressure_time_constants_s"])
        shoulder, elbow = replace(shoulder, time_constant=t1), replace(elbow, time_constant=t2)
    sensors = SensorParams(encoder_counts=int(options.get("encoder_counts", 20000)),
                           force_noise_n=float(options.get("force_noise_n", 0.1)))
    handle_mass = float(options.get("handle_mass_kg", HANDLE_MASS))
    if handle_mass < 0:
        raise ValueError(f"handle_mass_kg = {handle_mass} must be ≥ 0")

    healthy = muscles.HealthyActivity(task)
    patient = pt.make_patient(task, affected, healthy)
    return SimParams(arm=arm_params_with_patient(arm, handle_mass, patient.impedance), patient=patient,
                     healthy=healthy, shoulder=shoulder, elbow=elbow, sensors=sensors,
                     emg=EmgParams(channels=CHANNELS, hum_mV=hum_mV, mains_hz=mains_hz), handle_mass=handle_mass,
                     profile=profile, schedule=schedule if isinstance(schedule, str) else "custom")


def _check_patient(profile: str, patient_overrides: dict[str, Any]) -> None:
    if profile not in PROFILES:
        raise ValueError(f"unknown patient profile {profile!r}; choose one of {', '.join(PROFILES)}")
    unknown = set(patient_overrides) - set(pt.AffectedArm.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown patient parameter(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(pt.AffectedArm.__dataclass_fields__)}")


def affected_arm(profile: str = "moderate", schedule: str | shared.Schedule = "active",
                 **patient_overrides: Any) -> pt.AffectedArm:
    """The affected arm of a profile and behaviour schedule with ``patient_overrides`` applied; an unknown
    profile, schedule or parameter, or a bad value → ValueError (the messages of :func:`make_params`)."""
    _check_patient(profile, patient_overrides)
    plan = shared.schedule(schedule) if isinstance(schedule, str) else tuple(schedule)
    return replace(PROFILES[profile], **{"schedule": plan, **patient_overrides})


def with_patient(params: SimParams, profile: str = "moderate", schedule: str | shared.Schedule = "active",
                 hum_mV: float = 0.0, mains_hz: float = 50.0, **patient_overrides: Any) -> SimParams:
    """``params`` with another virtual patient (profile, schedule, ``patient_overrides``) and mains hum
    (hum_mV mV at mains_hz Hz); the robot, the sensors, the task and the healthy arm stay as they are (the
    device options). ValueError as :func:`make_params`."""
    affected = affected_arm(profile, schedule, **patient_overrides)
    patient = pt.make_patient(params.patient.task, affected, params.healthy, params.patient.impedance)
    return replace(params, patient=patient, emg=replace(params.emg, hum_mV=hum_mV, mains_hz=mains_hz),
                   profile=profile, schedule=schedule if isinstance(schedule, str) else "custom")


def _check_reach(arm: pl.ArmParams, task: CircleTask) -> None:
    """The circle must lie where the elbow stays inside its range (else the reference would be clipped)."""
    import math

    from devices.sim.end_effector import kinematics as kin

    for k in range(72):
        a = 2.0 * math.pi * k / 72
        x, y = task.center_x + task.radius * math.cos(a), task.center_y + task.radius * math.sin(a)
        c2 = (x * x + y * y - arm.L1**2 - arm.L2**2) / (2.0 * arm.L1 * arm.L2)
        q1, q2 = kin.inverse(arm.L1, arm.L2, x, y)
        if not (-1.0 < c2 < 1.0 and arm.q2_min <= q2 <= arm.q2_max and arm.q1_min <= q1 <= arm.q1_max):
            raise ValueError(f"the task circle (centre ({task.center_x}, {task.center_y}) m, radius {task.radius} m) "
                             f"leaves the robot's joint range at ({x:.3f}, {y:.3f}) m")
