"""Recording columns: the telemetry series a controller publishes, their units and meaning.

The runtime publishes these names in ``TelemetryBatch.series``, the recorder stores them, the REST API
and CSV export return them in this order, and the dashboard plots them. One place defines them.
"""

from __future__ import annotations

from typing import NamedTuple


class Column(NamedTuple):
    name: str
    unit: str
    description: str


TIME = Column("t", "s", "device clock")

TPI_COLUMNS: tuple[Column, ...] = (
    Column("theta_ref", "rad", "healthy-arm reference angle θ_jr"),
    Column("theta", "rad", "affected arm / exoskeleton output link angle θ_j"),
    Column("theta_compliant", "rad", "compliant reference θ_jd tracked by the position controller"),
    Column("theta_motor", "rad", "main frame angle θ_1"),
    Column("stiffness", "N·m/rad", "actual VSA stiffness K(θ_2)"),
    Column("stiffness_setpoint", "N·m/rad", "commanded stiffness K^TPI after ramping"),
    Column("K_d", "N·m/rad", "reference stiffness from the healthy arm's sEMG"),
    Column("tpi", "1", "task performance index, 0…1"),
    Column("mode", "code", "assistance mode (from TPI, held ≥ 0.2 s): 0 patient_in_charge, 1 cooperation, "
                           "2 robot_in_charge"),
    Column("tau_h", "N·m", "sensorless estimate of the patient's torque τ̂_h"),
    Column("motor_torque", "N·m", "commanded main motor torque τ_1"),
    Column("interaction", "N·m", "measured spring torque K(θ_1 − θ_j)"),
    Column("emg_biceps", "1", "normalised biceps activation of the healthy arm"),
    Column("emg_triceps", "1", "normalised triceps activation of the healthy arm"),
)

MODE_CODES: dict[str, int] = {"patient_in_charge": 0, "cooperation": 1, "robot_in_charge": 2}
MODE_NAMES: dict[int, str] = {code: name for name, code in MODE_CODES.items()}

COLUMNS_BY_CONTROLLER: dict[str, tuple[Column, ...]] = {"tpi": TPI_COLUMNS}


def column_names(controller: str) -> list[str]:
    """Series names of ``controller`` in recording order (without the time column)."""
    return [column.name for column in COLUMNS_BY_CONTROLLER[controller]]
