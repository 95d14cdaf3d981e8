"""EMG-to-force map T_F and EMG-to-stiffness map T_c by projected gradient descent (Mapping paper §4.2).

Both models are linear in the unknown matrix: Y = T X with X the activities and Y the measured outputs,
  F_end = T_F P          (eq. 17),  P the (4,) activities, F_end the (2,) endpoint force (N);
  K_e   = T_c P_k        (eq. 22),  P_k = N_F P, K_e = K_end - K_end0 the (2,) stiffness change (N/m).
With n samples as rows (X: (n, k), Y: (n, m)) the fit minimises
  J(T) = 1/(2n) sum_i ||T x_i - y_i||^2      over T in C,
by T <- Pi_C(T - s grad J), grad J = T G - R, G = X^T X / n (k, k), R = Y^T X / n (m, k).

Constraint set C: the paper names the algorithm but prints no constraint set. The choice here is a box
(element-wise bounds `lower`, `upper`, broadcastable to (m, k)), unconstrained by default; with no bounds
the method is plain gradient descent and converges to the ordinary least-squares solution.

Identifiability of T_c: P_k lies in the 2-D kernel of T_F, so only T_c N_F (rows in ker T_F) is determined
by data; the component of T_c along the rows of T_F never affects T_c P_k. Starting from T = 0, gradient
descent stays in the row space of the data and converges to the minimum-norm solution, i.e. that part.
(The paper's printed T_c has about 19 % of its Frobenius norm along the rows of its T_F.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MapFit:
    """Result of a map fit.

    T: the fitted map, shape (m, k) (unit of Y per unit of X: N for T_F, N/m for T_c).
    iterations: gradient steps taken.
    converged: the relative step fell below the tolerance before max_iter.
    residual: RMS of Y - X T^T per output, shape (m,), unit of Y.
    step: the step size used, in 1 / unit(X)^2.
    """

    T: np.ndarray
    iterations: int
    converged: bool
    residual: np.ndarray
    step: float


def projected_gradient_descent(
    X,
    Y,
    *,
    lower=None,
    upper=None,
    step: float | None = None,
    max_iter: int = 20000,
    tol: float = 1e-10,
    T0=None,
) -> MapFit:
    """Fit Y ≈ X T^T for T (m, k) by projected gradient descent on the box [lower, upper] (see module doc).

    X: regressors, shape (n, k); Y: outputs, shape (n, m); n samples as rows.
    lower, upper: element-wise bounds on T, scalars or broadcastable to (m, k); None = unbounded.
    step: gradient step; None = 1 / L with L = lambda_max(X^T X / n), the Lipschitz constant of grad J, which
      guarantees monotone descent; must satisfy 0 < step < 2 / L (larger diverges).
    max_iter: iteration cap. tol: stop when ||T_new - T||_F <= tol * max(1, ||T||_F).
    T0: initial map (m, k); None = zeros projected into the box (zeros give the minimum-norm solution when
      the data do not determine T fully).
    """
    Xa = np.asarray(X, dtype=float)
    Ya = np.asarray(Y, dtype=float)
    if Xa.ndim != 2 or Ya.ndim != 2 or Xa.shape[0] != Ya.shape[0]:
        raise ValueError(f"X must be (n, k) and Y (n, m) with the same n, got {Xa.shape}, {Ya.shape}")
    if Xa.shape[0] == 0:
        raise ValueError("no samples")
    if not (np.all(np.isfinite(Xa)) and np.all(np.isfinite(Ya))):
        raise ValueError("X and Y must be finite")
    n, k = Xa.shape
    m = Ya.shape[1]
    lo = np.broadcast_to(-np.inf if lower is None else np.asarray(lower, dtype=float), (m, k))
    hi = np.broadcast_to(np.inf if upper is None else np.asarray(upper, dtype=float), (m, k))
    if np.any(lo > hi):
        raise ValueError("lower bound above upper bound")
    if max_iter < 1 or not tol > 0:
        raise ValueError("max_iter must be >= 1 and tol > 0")

    # Sufficient statistics: each iteration costs O(m k^2), independent of n.
    G = Xa.T @ Xa / n
    R = Ya.T @ Xa / n
    L = float(np.linalg.eigvalsh(G)[-1])
    if L <= 0:
        raise ValueError("X is all zero: nothing to fit")
    s = 1.0 / L if step is None else float(step)
    if not 0 < s < 2.0 / L:
        raise ValueError(f"step {s} outside (0, 2/L) = (0, {2.0 / L}): gradient descent would diverge")

    T = np.zeros((m, k)) if T0 is None else np.array(T0, dtype=float).reshape(m, k)
    T = np.clip(T, lo, hi)
    converged = False
    it = 0
    while it < max_iter:
        it += 1
        T_new = np.clip(T - s * (T @ G - R), lo, hi)
        delta = np.linalg.norm(T_new - T)
        T = T_new
        if delta <= tol * max(1.0, np.linalg.norm(T)):
            converged = True
            break
    residual = np.sqrt(np.mean((Ya - Xa @ T.T) ** 2, axis=0))
    T.setflags(write=False)
    return MapFit(T=T, iterations=it, converged=converged, residual=residual, step=s)


def fit_force_map(P, F, **options) -> MapFit:
    """EMG-to-force map T_F from (P, F_end) samples by projected gradient descent on F_end = T_F P (eq. 17).

    P: muscle activities, shape (n, k) (the paper: k = 4, dimensionless). F: endpoint forces, shape (n, m)
    (the paper: m = 2, [F_x, F_y] in N). Returns MapFit with T = T_F, shape (m, k), N per unit activity.
    options: lower, upper, step, max_iter, tol, T0 of :func:`projected_gradient_descent`.
    """
    return projected_gradient_descent(P, F, **options)


def fit_stiffness_map(P_k, K_end, K_0, **options) -> MapFit:
    """EMG-to-stiffness map T_c from (P_k, K_end) samples by projected gradient descent on eq. 22.

    P_k: null-space activities N_F P, shape (n, k). K_end: measured endpoint stiffness per sample
    [K_xx, K_yy], shape (n, m), N/m (from eq. 18 during contraction). K_0: intrinsic stiffness at rest
    K_end0, shape (m,) (the per-axis diagonal), N/m. Fits K_e = K_end - K_0 = T_c P_k.
    Returns MapFit with T = T_c, shape (m, k), N/m per unit activity. Only T_c N_F is identifiable (module
    doc); from the default T0 = 0 the fit is that part. options: as :func:`projected_gradient_descent`.
    """
    K = np.asarray(K_end, dtype=float)
    K0 = np.asarray(K_0, dtype=float)
    if K.ndim != 2 or K0.shape != (K.shape[1],):
        raise ValueError(f"K_end must be (n, m) and K_0 (m,), got {K.shape}, {K0.shape}")
    return projected_gradient_descent(P_k, K - K0, **options)
