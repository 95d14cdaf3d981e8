"""Hill-type (Thelen 2003) muscles and the two-muscle elbow model that gives K_d."""

from .elbow import (
    ElbowModel,
    ElbowTorques,
    MomentArmPolynomial,
    elbow_stiffness,
    elbow_torques,
)
from .thelen2003 import (
    MuscleEquilibrium,
    Thelen2003Muscle,
    active_force_length,
    force_velocity,
    passive_force_length,
    tendon_force_length,
    tendon_strain_from_force,
)

__all__ = [
    "ElbowModel",
    "ElbowTorques",
    "MomentArmPolynomial",
    "MuscleEquilibrium",
    "Thelen2003Muscle",
    "active_force_length",
    "elbow_stiffness",
    "elbow_torques",
    "force_velocity",
    "passive_force_length",
    "tendon_force_length",
    "tendon_strain_from_force",
]
