"""Force-map null space of the Mapping paper (eq. 13-15): the muscle co-activations that change no force."""

from __future__ import annotations

import numpy as np


def force_null_space(T_F) -> np.ndarray:
    """N_F = I - T_F^R T_F with the right inverse T_F^R = T_F^T (T_F T_F^T)^-1 (eq. 14).

    T_F: EMG-to-force map, shape (m, k) with m < k and full row rank (the paper: (2, 4), N per unit activity).
    Returns N_F, shape (k, k), dimensionless: the orthogonal projector onto the kernel of T_F, so
    T_F N_F = 0, N_F^2 = N_F, N_F^T = N_F and trace N_F = k - m. P_k = N_F P (eq. 15).

    Erratum (SCIENCE.md §4): the paper's printed N_F is not a projector; only its diagonal is legible.
    """
    T = np.asarray(T_F, dtype=float)
    if T.ndim != 2 or T.shape[0] >= T.shape[1]:
        raise ValueError(f"T_F must be (m, k) with m < k, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError("T_F must be finite")
    gram = T @ T.T
    # A (near) rank-deficient T_F has no right inverse: the "null space" would silently absorb
    # force-producing activity, so refuse instead of returning a wrong projector.
    if np.linalg.cond(gram) > 1e12:
        raise ValueError("T_F is rank deficient: T_F T_F^T is singular")
    # solve() rather than inv(): same result, better conditioned.
    N = np.eye(T.shape[1]) - T.T @ np.linalg.solve(gram, T)
    # Symmetrise: the exact projector is symmetric; this removes rounding asymmetry (~1e-16).
    return 0.5 * (N + N.T)
