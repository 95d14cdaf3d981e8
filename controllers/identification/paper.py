"""Identified values printed in the Mapping paper (Guo, Li et al., Sensors 2024, §5.1, Table 2), SI units.

One place for the paper's numbers, so code and tests quote the same values. Arrays are read-only.
Muscle order of the 4 activity channels (columns): biceps long head, deltoid clavicular part,
triceps lateral head, deltoid scapular part. Rows: endpoint X, Y.
"""

from __future__ import annotations

import numpy as np


def _frozen(values) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


#: EMG-to-force map T_F (N per unit activity), shape (2, 4): F_end = T_F P (eq. 17).
PAPER_T_F = _frozen([[0.306, 0.152, -0.185, 0.651], [0.876, -0.319, 0.583, -0.582]])

#: EMG-to-stiffness map T_c (N/m per unit activity), shape (2, 4): K_end = K_end0 + T_c P_k (eq. 16).
PAPER_T_C = _frozen([[293.8, 494.4, -217.8, -390.1], [327.2, 583.5, -353.1, -496.3]])

#: Intrinsic endpoint impedance at rest (Table 2), per axis (X, Y): the diagonals of M_0, B_0, K_0.
PAPER_M_0 = _frozen([0.21, 0.15])  # kg
PAPER_B_0 = _frozen([14.9, 25.2])  # N s/m
PAPER_K_0 = _frozen([194.1, 178.3])  # N/m

#: The null-space matrix N_F as the extracted text prints it, shape (4, 4). Erratum (SCIENCE.md §4): it is
#: not a projector as printed. Its diagonal is legible; every printed off-diagonal entry reads as 1 + N_ij
#: (e.g. 0.7430 where N_13 = -0.2570), so the signs and leading digits were lost in extraction.
PAPER_N_F_PRINTED = _frozen(
    [
        [0.1088, 1.0967, 0.7430, 0.8533],
        [1.0967, 0.9165, 1.1356, 0.7791],
        [0.7430, 1.1356, 0.7669, 1.3071],
        [0.8533, 0.7791, 1.3071, 0.2078],
    ]
)

#: The legible diagonal of N_F, printed to 4 decimals.
PAPER_N_F_DIAGONAL = _frozen(np.diag(PAPER_N_F_PRINTED))
