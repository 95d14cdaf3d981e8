"""JSI adaptive impedance with flexible prescribed performance (Cao, Ma et al., IEEE/ASME TMECH 2025) for the
2-DOF cable-driven arm: SCIENCE.md §5."""

from .arm import ArmModel, TaskModel, forward, jacobian, jacobian_dot, joint_dynamics, task_model
from .controller import (
    AXES,
    MODES,
    PpcInputs,
    PpcOutputs,
    PpcParams,
    PpcState,
    derived_mode,
    initial_state,
    step,
    strength_index,
)
from .jsi import ACTIVATION_FLOOR, elbow_torque, jsi_from_torque, joint_strength_index
from .transform import Transformed, bound, flexible_rho_inf, inverse, transform

__all__ = [
    "ACTIVATION_FLOOR",
    "AXES",
    "ArmModel",
    "MODES",
    "PpcInputs",
    "PpcOutputs",
    "PpcParams",
    "PpcState",
    "TaskModel",
    "Transformed",
    "bound",
    "derived_mode",
    "elbow_torque",
    "flexible_rho_inf",
    "forward",
    "initial_state",
    "inverse",
    "jacobian",
    "jacobian_dot",
    "joint_dynamics",
    "joint_strength_index",
    "jsi_from_torque",
    "step",
    "strength_index",
    "task_model",
    "transform",
]
