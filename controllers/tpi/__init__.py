"""TPI variable stiffness control (Yang, Guo et al., IEEE/ASME TMECH 2023) for the PVSED."""

from .backstepping import BacksteppingGains, BacksteppingResult, backstepping_control
from .controller import (
    TpiInputs,
    TpiOutputs,
    TpiParams,
    TpiState,
    forced_target,
    forearm_inertia,
    initial_state,
    mode_radii,
    reference_stiffness,
    step,
)
from .impedance import ImpedanceState, ReferenceFilterState, impedance_step, reference_filter_step
from .index import MODES, calibrate_a, derived_mode, rate_limit, tpi_index, tpi_stiffness
from .plant import (
    FilterState,
    PvsedPlant,
    TorqueObserverState,
    human_torque_estimate,
    lowpass2_step,
    torque_observer_seed,
    torque_observer_step,
)

__all__ = [
    "MODES",
    "BacksteppingGains",
    "BacksteppingResult",
    "FilterState",
    "ImpedanceState",
    "PvsedPlant",
    "ReferenceFilterState",
    "TpiInputs",
    "TpiOutputs",
    "TpiParams",
    "TorqueObserverState",
    "TpiState",
    "backstepping_control",
    "calibrate_a",
    "derived_mode",
    "lowpass2_step",
    "forced_target",
    "forearm_inertia",
    "human_torque_estimate",
    "impedance_step",
    "initial_state",
    "mode_radii",
    "rate_limit",
    "reference_filter_step",
    "reference_stiffness",
    "step",
    "tpi_index",
    "torque_observer_seed",
    "torque_observer_step",
    "tpi_stiffness",
]
