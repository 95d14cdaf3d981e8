"""Co-contraction index TCI and contraction rate psi_co (Mapping paper eq. 19-21)."""

from __future__ import annotations

import numpy as np


def co_contraction_index(T_F, P) -> np.ndarray:
    """TCI = S_xx + S_yy with [S_xx, S_yy] = |T_F| P (eq. 19-20), |.| element-wise.

    T_F: EMG-to-force map, shape (2, k) (N per unit activity). P: muscle activities (dimensionless, >= 0),
    shape (k,) for one sample or (n, k) for n samples. Returns TCI in N (the unit of |T_F| P): a 0-d array
    for P of shape (k,), shape (n,) for P of shape (n, k).

    Taking |T_F| makes agonist and antagonist activity add up instead of cancelling, which is what
    distinguishes co-contraction from net force.
    """
    T = np.abs(np.asarray(T_F, dtype=float))
    p = np.asarray(P, dtype=float)
    if T.ndim != 2:
        raise ValueError(f"T_F must be 2-D, got shape {T.shape}")
    if p.ndim not in (1, 2) or p.shape[-1] != T.shape[1]:
        raise ValueError(f"P must be ({T.shape[1]},) or (n, {T.shape[1]}), got shape {p.shape}")
    S = p @ T.T  # (..., 2): [S_xx, S_yy] per sample
    return np.asarray(S.sum(axis=-1))


def co_contraction_rate(TCI, TCI_min: float, TCI_max: float) -> np.ndarray:
    """psi_co = (TCI - TCI_min) / (TCI_max - TCI_min), clipped to [0, 1] (eq. 21).

    TCI: scalar or any array shape (N); TCI_min (relaxed) < TCI_max (full contraction), same unit.
    Returns an array of the shape of TCI, dimensionless: 0 relaxed, 1 full contraction. The clip keeps
    samples outside the calibration range (noise below rest, efforts above the calibrated maximum) in range.
    """
    lo, hi = float(TCI_min), float(TCI_max)
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"need finite TCI_min < TCI_max, got {lo}, {hi}")
    t = np.asarray(TCI, dtype=float)
    return np.clip((t - lo) / (hi - lo), 0.0, 1.0)
