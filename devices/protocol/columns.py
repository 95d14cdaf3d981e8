"""Recording columns: the telemetry series a controller publishes, their units and meaning.

This is the project's canonical recording format (``docs/recording-format.md``): the runtime publishes these
names in ``TelemetryBatch.series``, the recorder stores them, the REST API and CSV export return them in this
order, ``controllers.simulate --out`` writes them, the replay adapter reads them, and the dashboard plots them.
One place defines them.

Shared names, for each joint ``i`` (0-based): ``q_ref_i``, ``q_i``, ``q_cmd_i`` (rad), ``stiffness_i``,
``stiffness_ref_i``, ``tau_h_i``, ``tau_cmd_i`` (N·m); ``mode``; ``emg_<muscle>`` (normalised envelopes).
Law-specific ones: ``tpi``; ``jsi_i``, ``err_i``, ``bound_i``; ``x``, ``y``, ``x_ref``, ``y_ref``,
``force_x``, ``force_y``. What ``stiffness_i`` measures depends on the law (a joint stiffness for TPI, an
endpoint stiffness per task axis for the mapping, the impedance in transformed error for PPC): the unit and
the description below say which, per controller.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Column(NamedTuple):
    name: str
    unit: str
    description: str


TIME = Column("t", "s", "device clock")

MODE_CODES: dict[str, int] = {"patient_in_charge": 0, "cooperation": 1, "robot_in_charge": 2}
MODE_NAMES: dict[int, str] = {code: name for name, code in MODE_CODES.items()}


def mode_name(code: float) -> str:
    """The mode a recorded ``mode`` value stands for ("" for NaN: no mode shown yet)."""
    return MODE_NAMES.get(int(code), "") if math.isfinite(code) else ""

MODE = Column("mode", "code", "assistance mode shown to people (held ≥ 0.2 s unless forced): "
                              "0 patient_in_charge, 1 cooperation, 2 robot_in_charge")

JOINTS_2DOF = ("shoulder", "elbow")
AXES = ("x", "y")


def _per_joint(name: str, unit: str, text: str) -> tuple[Column, ...]:
    """``name_0``, ``name_1`` for the 2-DOF arms' shoulder and elbow; ``{j}`` in the text is the joint."""
    return tuple(Column(f"{name}_{i}", unit, text.format(j=j)) for i, j in enumerate(JOINTS_2DOF))


def _per_axis(name: str, unit: str, text: str) -> tuple[Column, ...]:
    """``name_0``, ``name_1`` along the task axes x, y; ``{a}`` in the text is the axis."""
    return tuple(Column(f"{name}_{i}", unit, text.format(a=a)) for i, a in enumerate(AXES))


def _emg(muscles: tuple[str, ...], arm: str) -> tuple[Column, ...]:
    return tuple(Column(f"emg_{m}", "1", f"normalised {m.replace('_', ' ')} activation ({arm})") for m in muscles)


TPI_COLUMNS: tuple[Column, ...] = (
    Column("q_ref_0", "rad", "healthy-arm reference angle θ_jr"),
    Column("q_0", "rad", "affected arm / exoskeleton output link angle θ_j"),
    Column("q_cmd_0", "rad", "compliant reference θ_jd tracked by the position controller"),
    Column("q_motor_0", "rad", "main frame angle θ_1"),
    Column("stiffness_0", "N·m/rad", "commanded VSA stiffness K^TPI after ramping"),
    Column("stiffness_ref_0", "N·m/rad", "reference stiffness K_d from the healthy arm's sEMG"),
    Column("stiffness_measured_0", "N·m/rad", "actual VSA stiffness K(θ_2) reported by the device"),
    Column("tpi", "1", "task performance index, 0…1"),
    MODE,
    Column("tau_h_0", "N·m", "sensorless estimate of the patient's torque τ̂_h"),
    Column("tau_cmd_0", "N·m", "commanded main motor torque τ_1"),
    Column("tau_int_0", "N·m", "measured spring torque K(θ_1 − θ_j)"),
    *_emg(("biceps", "triceps"), "healthy arm"),
)

_MAPPING_MUSCLES = ("biceps_long", "deltoid_clav", "triceps_lat", "deltoid_scap")  # the paper's four
MAPPING_COLUMNS: tuple[Column, ...] = (
    *_per_joint("q_ref", "rad", "{j} angle of the task trajectory X_d (inverse kinematics)"),
    *_per_joint("q", "rad", "measured {j} angle"),
    *_per_joint("q_cmd", "rad", "{j} angle of the compliant reference X_r tracked by the joint loop"),
    *_per_axis("stiffness", "N/m", "applied endpoint stiffness K_d along {a} (K_endh − K_enda, ramped)"),
    *_per_axis("stiffness_ref", "N/m", "healthy arm's endpoint stiffness K_endh along {a}"),
    *_per_axis("stiffness_affected", "N/m", "affected arm's endpoint stiffness K_enda along {a}"),
    Column("share", "1", "share of assistance (K_d − floor) / (k_max − floor) that names the mode"),
    MODE,
    *_per_joint("tau_h", "N·m", "patient's {j} torque from the handle force, Jᵀ F"),
    *_per_joint("tau_cmd", "N·m", "commanded {j} torque"),
    Column("x", "m", "handle position x (robot frame, forward kinematics of q)"),
    Column("y", "m", "handle position y"),
    Column("x_ref", "m", "task trajectory X_d, x"),
    Column("y_ref", "m", "task trajectory X_d, y"),
    Column("x_cmd", "m", "compliant reference X_r, x"),
    Column("y_cmd", "m", "compliant reference X_r, y"),
    Column("force_x", "N", "handle force of the patient on the robot, x"),
    Column("force_y", "N", "handle force of the patient on the robot, y"),
    *_emg(tuple(f"healthy_{m}" for m in _MAPPING_MUSCLES), "healthy arm"),
    *_emg(tuple(f"affected_{m}" for m in _MAPPING_MUSCLES), "affected arm"),
)

PPC_COLUMNS: tuple[Column, ...] = (
    *_per_joint("q_ref", "rad", "reference {j} angle"),
    *_per_joint("q", "rad", "measured {j} angle"),
    *_per_joint("q_cmd", "rad", "{j} angle the law tracks (the reference itself: no compliant reference)"),
    *_per_axis("stiffness", "N·m", "applied stiffness K = K_d + K_a along {a}, in transformed error "
                                   "(the handle feels ≈ K/ξ² N/m)"),
    *_per_axis("stiffness_ref", "N·m", "fixed stiffness K_d along {a}, in transformed error"),
    *_per_axis("damping", "N·m·s", "applied damping D = D_d + D_a along {a}, in transformed error"),
    *_per_axis("jsi", "1", "joint strength index φ applied along {a} (one index for both axes, "
                           "as in the paper)"),
    *_per_axis("err", "m", "handle error e = x − x_d along {a}"),
    *_per_axis("bound", "m", "prescribed-performance bound μρ(t) along {a}: the error stays inside ±bound"),
    Column("tank", "N·m", "energy in the tank that pays for the stiffness variation"),
    MODE,
    *_per_joint("tau_h", "N·m", "patient's {j} torque: not measured on this device (no force sensor), NaN"),
    *_per_joint("tau_cmd", "N·m", "commanded {j} torque"),
    Column("x", "m", "handle position x (forward, forward kinematics of q)"),
    Column("y", "m", "handle position y (up)"),
    Column("x_ref", "m", "desired handle position x_d, x"),
    Column("y_ref", "m", "desired handle position x_d, y"),
    *_emg(("biceps", "triceps", "deltoid_anterior", "deltoid_posterior"), "affected arm"),
)

COLUMNS_BY_CONTROLLER: dict[str, tuple[Column, ...]] = {
    "tpi": TPI_COLUMNS,
    "stiffness_mapping": MAPPING_COLUMNS,
    "prescribed_performance": PPC_COLUMNS,
}


def calibration_columns(channels: list[str]) -> tuple[Column, ...]:
    """Columns of an MVC calibration trial's live telemetry: the raw envelope of each sEMG channel."""
    return tuple(Column(f"mvc_envelope_{name}", "mV", f"sEMG envelope of {name.replace('_', ' ')} during the "
                                                      f"MVC trial (before normalisation)") for name in channels)


def column_names(controller: str) -> list[str]:
    """Series names of ``controller`` in recording order (without the time column)."""
    return [column.name for column in COLUMNS_BY_CONTROLLER[controller]]


def units(controller: str) -> dict[str, str]:
    """Column name → unit for ``controller``, the time column included."""
    return {c.name: c.unit for c in (TIME, *COLUMNS_BY_CONTROLLER[controller])}


def _check_unique() -> None:
    for controller, columns in COLUMNS_BY_CONTROLLER.items():
        names = [c.name for c in columns]
        assert len(names) == len(set(names)), f"{controller}: duplicate column names"


_check_unique()
