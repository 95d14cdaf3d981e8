"""Identification of the sEMG-to-endpoint force/stiffness model (Mapping paper, Guo, Li et al., Sensors 2024, §4).

- :func:`force_null_space` — N_F, the projector onto the kernel of T_F (eq. 14-15);
- :func:`fit_force_map`, :func:`fit_stiffness_map` — T_F and T_c by projected gradient descent (eq. 17, 22);
- :func:`fit_endpoint_impedance` — intrinsic (M_0, B_0, K_0) per axis by least squares (eq. 18);
- :func:`co_contraction_index`, :func:`co_contraction_rate` — TCI and psi_co (eq. 19-21);
- ``PAPER_*`` — the paper's identified values (paper.py).
Pure functions: no clock, no I/O.
"""

from .cocontraction import co_contraction_index, co_contraction_rate
from .impedance import ImpedanceFit, fit_endpoint_impedance
from .maps import MapFit, fit_force_map, fit_stiffness_map, projected_gradient_descent
from .null_space import force_null_space
from .paper import (
    PAPER_B_0,
    PAPER_K_0,
    PAPER_M_0,
    PAPER_N_F_DIAGONAL,
    PAPER_N_F_PRINTED,
    PAPER_T_C,
    PAPER_T_F,
)

__all__ = [
    "ImpedanceFit",
    "MapFit",
    "PAPER_B_0",
    "PAPER_K_0",
    "PAPER_M_0",
    "PAPER_N_F_DIAGONAL",
    "PAPER_N_F_PRINTED",
    "PAPER_T_C",
    "PAPER_T_F",
    "co_contraction_index",
    "co_contraction_rate",
    "fit_endpoint_impedance",
    "fit_force_map",
    "fit_stiffness_map",
    "force_null_space",
    "projected_gradient_descent",
]
