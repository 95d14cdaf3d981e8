"""Muscle activities of the arms from the paper's endpoint force/stiffness model (SCIENCE.md §4, eq. 11–16).

Four muscles, in this order: biceps long head, deltoid clavicular, triceps lateral, deltoid scapular.
Activities P ∈ [0, 1] (fraction of MVC). The paper's model, with its identified values:

    F_end = T_F P                      T_F = [[0.306, 0.152, −0.185, 0.651], [0.876, −0.319, 0.583, −0.582]]
    K_end = K_end0 + T_c N_F P         T_c = [[293.8, 494.4, −217.8, −390.1], [327.2, 583.5, −353.1, −496.3]] N/m
    N_F = I − T_F^R T_F,  T_F^R = T_Fᵀ (T_F T_Fᵀ)⁻¹,   K_end0 = (194.1, 178.3) N/m (Table 2)

(N_F computed; its diagonal 0.1088, 0.9165, 0.7669, 0.2078 is the paper's legible one.)

The healthy arm's activities solve, at each instant, a least-squares problem on the box [0, 1]⁴:

    P = argmin ‖(K_end0 + T_c N_F P − K_target) / σ_K‖² + ‖(T_F P − F_needed) / σ_F‖²,   0 ≤ P ≤ 1

with K_target = (550, 450) N/m (the paper's healthy-limb stiffness during the circle), σ_K = 10 N/m,
σ_F = 0.05 N. Written as P = T_F^R F + N_F c this is the brief's "c chosen by least squares with P kept in
[0, 1]"; solved exactly by enumerating the 3⁴ faces of the box (each free coordinate at the unconstrained
optimum of its face; the best feasible candidate is the minimum of the convex problem).

What the paper's numbers allow — and why the stiffness is ≈ (511, 479), not (550, 450):
- the null space of T_F meets the positive orthant only at 0, so co-contraction without a net endpoint
  force is impossible in this model, and the forces T_F P are below about 1.5 N;
- over the whole box the reachable K_end is a thin zonotope; (550, 450) lies outside it. The closest point
  is K ≈ (512, 478) N/m with P ≈ (0.39, 1.0, 1.0, 0.0) and a net force T_F P ≈ (0.09, 0.61) N — the
  deltoid clavicular and triceps lateral at full activation. (The paper's own activities must have been
  on another scale; with P ∈ [0, 1] this is as close as its T_c and K_0 get.)
- F_needed(t) = F_hold + B_task·Ẋ(t): the static force of that closest co-contraction pattern plus the
  drag of moving the hand round the circle (B_task = 3 N·s/m, 0.16 N at the circle's speed). Along the
  circle the activities then modulate with the phase (biceps ≈ 0.25…0.6, deltoid scapular 0…0.17) while
  K stays at ≈ (511 ± 2, 479 ± 4) N/m — "fluctuating at a constant level", as the paper's Fig. 9 shows.

The affected arm's activities are the healthy pattern of its (delayed) intended motion scaled by its
strength, P_a = s·P_h: its model stiffness is K_end0 + s·(K_h − K_end0), so K_d = K_endh − K_enda =
(1 − s)(K_h − K_end0) — more assistance for a weaker arm (see ``patient.py``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from devices.sim.end_effector.task import CircleTask, circle_array

MUSCLES = ("biceps_long", "deltoid_clav", "triceps_lat", "deltoid_scap")

T_F = ((0.306, 0.152, -0.185, 0.651), (0.876, -0.319, 0.583, -0.582))
T_C = ((293.8, 494.4, -217.8, -390.1), (327.2, 583.5, -353.1, -496.3))
K_END0 = (194.1, 178.3)  # N/m, Table 2
M_END0 = (0.21, 0.15)  # kg, Table 2
B_END0 = (14.9, 25.2)  # N·s/m, Table 2


def null_space_projector(t_f=T_F) -> np.ndarray:
    """N_F = I − T_F^R T_F (4×4), T_F^R = T_Fᵀ (T_F T_Fᵀ)⁻¹."""
    tf = np.asarray(t_f, dtype=float)
    right_inverse = tf.T @ np.linalg.inv(tf @ tf.T)
    return np.eye(tf.shape[1]) - right_inverse @ tf


def endpoint_force(activity, t_f=T_F) -> np.ndarray:
    """F_end = T_F P (N): activity (4,) or (n, 4) → (2,) or (n, 2)."""
    return np.asarray(activity, dtype=float) @ np.asarray(t_f, dtype=float).T


def endpoint_stiffness(activity, t_f=T_F, t_c=T_C, k0=K_END0) -> np.ndarray:
    """K_end = K_end0 + T_c N_F P (N/m, diagonal entries x, y): (4,) or (n, 4) → (2,) or (n, 2)."""
    projected = np.asarray(activity, dtype=float) @ null_space_projector(t_f).T
    return np.asarray(k0, dtype=float) + projected @ np.asarray(t_c, dtype=float).T


def box_least_squares(a: np.ndarray, b: np.ndarray, upper: float = 1.0) -> np.ndarray:
    """argmin ‖a x − b_j‖ over 0 ≤ x ≤ upper for every column b_j: a (m, k), b (m, n) → x (k, n).

    Exact for small k: every face of the box (each coordinate at 0, at ``upper`` or free) gives a
    candidate, the free coordinates at the least-squares optimum of the face (pseudo-inverse); the feasible
    candidate of lowest cost is the minimum (the problem is convex)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    k, n = a.shape[1], b.shape[1]
    best = np.full(n, np.inf)
    x_best = np.zeros((k, n))
    tol = 1e-10 * max(upper, 1.0)
    for pattern in itertools.product((0, 1, 2), repeat=k):  # 0 at the lower bound, 1 at the upper, 2 free
        fixed = np.array([upper if p == 1 else 0.0 for p in pattern])
        free = [i for i, p in enumerate(pattern) if p == 2]
        x = np.repeat(fixed[:, None], n, axis=1)
        if free:
            x[free, :] = np.linalg.pinv(a[:, free]) @ (b - (a @ fixed)[:, None])
        feasible = np.all((x >= -tol) & (x <= upper + tol), axis=0)
        cost = np.sum((a @ x - b) ** 2, axis=0)
        better = feasible & (cost < best)
        best[better] = cost[better]
        x_best[:, better] = x[:, better]
    return np.clip(x_best, 0.0, upper)


@dataclass(frozen=True)
class ActivityModel:
    """How the healthy arm's activities are chosen (see the module docstring)."""

    stiffness_target: tuple[float, float] = (550.0, 450.0)  # N/m
    stiffness_tolerance: float = 10.0  # σ_K, N/m
    force_tolerance: float = 0.05  # σ_F, N
    task_damping: float = 3.0  # B_task, N·s/m
    activity_max: float = 1.0
    table_rate_hz: float = 200.0  # the activities are tabulated over one start-up and one period, then interpolated

    @cached_property
    def _system(self) -> tuple[np.ndarray, np.ndarray]:
        n_f = null_space_projector()
        a = np.vstack([np.asarray(T_C) @ n_f / self.stiffness_tolerance, np.asarray(T_F) / self.force_tolerance])
        k_rhs = (np.asarray(self.stiffness_target) - np.asarray(K_END0)) / self.stiffness_tolerance
        return a, k_rhs

    @cached_property
    def holding_force(self) -> np.ndarray:
        """F_hold (N): the net force of the co-contraction closest to the stiffness target."""
        a, k_rhs = self._system
        p = box_least_squares(a[:2], k_rhs[:, None], self.activity_max)[:, 0]
        return endpoint_force(p)

    def solve(self, needed_force: np.ndarray) -> np.ndarray:
        """Activities (n, 4) for the endpoint forces needed, (n, 2) in N."""
        a, k_rhs = self._system
        f = np.asarray(needed_force, dtype=float)
        rhs = np.vstack([np.repeat(k_rhs[:, None], len(f), axis=1), f.T / self.force_tolerance])
        return box_least_squares(a, rhs, self.activity_max).T


class HealthyActivity:
    """The healthy arm's four activities as a function of time for a circle task: tabulated once over
    the start (rest + ramp) and one steady period at ``table_rate_hz``, linearly interpolated, periodic
    after the start. ``at(t)`` takes an array of times (s) and returns (n, 4)."""

    def __init__(self, task: CircleTask, model: ActivityModel | None = None):
        self.task = task
        self.model = model or ActivityModel()
        dt = 1.0 / self.model.table_rate_hz
        self._t = np.arange(0.0, task.steady_from + task.period_s + 2.0 * dt, dt)
        kin = circle_array(task, self._t)
        needed = self.model.holding_force[None, :] + self.model.task_damping * kin[:, 2:4]
        self._table = self.model.solve(needed)

    def at(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        task = self.task
        folded = np.where(t > task.steady_from + task.period_s,
                          task.steady_from + np.mod(t - task.steady_from, task.period_s), np.maximum(t, 0.0))
        return np.column_stack([np.interp(folded, self._t, self._table[:, i]) for i in range(4)])

    @cached_property
    def mean_stiffness(self) -> tuple[float, float]:
        """Mean K_end (N/m, x, y) of the activities over one steady period, through the paper's model."""
        t = self.task.steady_from + np.arange(0.0, self.task.period_s, 1.0 / self.model.table_rate_hz)
        k = endpoint_stiffness(self.at(t)).mean(axis=0)
        return float(k[0]), float(k[1])
