"""Intrinsic endpoint impedance (M_0, B_0, K_0) from small perturbations (Mapping paper eq. 18).

Per axis j the model F_H,j = M_j x''_j + B_j x'_j + K_j (x_j - x0_j) is linear in the unknowns, so each axis
is an ordinary least-squares problem on the regressor [x'', x', x - x0] (or [x'', x', x, 1] when x0 is to
be estimated). The paper identifies diagonal matrices (Table 2); cross-axis terms are not fitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImpedanceFit:
    """Per-axis endpoint impedance, each shape (d,) (the diagonals of the matrices of eq. 18).

    M_0 (kg), B_0 (N s/m), K_0 (N/m); x0: rest position used or estimated (m);
    residual: RMS of the force residual per axis (N).
    Unpacks as ``M_0, B_0, K_0 = fit``.
    """

    M_0: np.ndarray
    B_0: np.ndarray
    K_0: np.ndarray
    x0: np.ndarray
    residual: np.ndarray

    def __iter__(self):
        return iter((self.M_0, self.B_0, self.K_0))


def _as_columns(a, name: str) -> np.ndarray:
    v = np.asarray(a, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2:
        raise ValueError(f"{name} must be (n,) or (n, d), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite")
    return v


def fit_endpoint_impedance(x, xd, xdd, F_H, x0=None) -> ImpedanceFit:
    """Least-squares M, B, K per axis from perturbation data on F_H = M x'' + B x' + K (x - x0) (eq. 18).

    x (m), xd (m/s), xdd (m/s^2), F_H (N): shape (n, d) or (n,) for one axis, n samples. F_H is the
    interaction force acting on the arm's endpoint (applied through the handle), the sign in which eq. 18
    gives M, B, K > 0; the force the arm exerts on the handle (what a handle sensor may report) is -F_H.
    x0: rest (initial-point) position, shape (d,) (m). None: estimated per axis as an intercept, which is
    more robust than taking x[0] when the record does not start exactly at rest.
    Returns :class:`ImpedanceFit`. The excitation must contain frequencies around and above the arm's
    natural frequency sqrt(K/M), otherwise M is poorly determined (the regressor columns are near collinear).
    """
    X, V, A, F = (_as_columns(a, nm) for a, nm in ((x, "x"), (xd, "xd"), (xdd, "xdd"), (F_H, "F_H")))
    if not (X.shape == V.shape == A.shape == F.shape):
        raise ValueError(f"x, xd, xdd, F_H must have the same shape, got {X.shape}, {V.shape}, {A.shape}, {F.shape}")
    n, d = X.shape
    if x0 is not None:
        x0v = np.broadcast_to(np.asarray(x0, dtype=float), (d,)).copy()
    n_par = 3 if x0 is not None else 4
    if n < 2 * n_par:
        raise ValueError(f"need at least {2 * n_par} samples, got {n}")

    M = np.empty(d)
    B = np.empty(d)
    K = np.empty(d)
    x0_out = np.empty(d)
    res = np.empty(d)
    for j in range(d):
        if x0 is not None:
            Phi = np.column_stack((A[:, j], V[:, j], X[:, j] - x0v[j]))
        else:
            # F = M a + B v + K x + c with c = -K x0: the intercept carries the unknown rest position.
            Phi = np.column_stack((A[:, j], V[:, j], X[:, j], np.ones(n)))
        # Column scaling: x'' is ~1e3 times x in magnitude; equilibrating keeps lstsq's rank decision sane.
        scale = np.linalg.norm(Phi, axis=0)
        if np.any(scale == 0):
            raise ValueError(f"axis {j}: a regressor column is identically zero (no excitation)")
        theta, *_ = np.linalg.lstsq(Phi / scale, F[:, j], rcond=None)
        theta = theta / scale
        M[j], B[j], K[j] = theta[:3]
        if x0 is not None:
            x0_out[j] = x0v[j]
        else:
            x0_out[j] = -theta[3] / K[j] if K[j] != 0 else np.nan
        res[j] = np.sqrt(np.mean((F[:, j] - Phi @ theta) ** 2))
    for a in (M, B, K, x0_out, res):
        a.setflags(write=False)
    return ImpedanceFit(M_0=M, B_0=B, K_0=K, x0=x0_out, residual=res)
