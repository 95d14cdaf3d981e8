"""Low-speed stick–slip ("crawling") friction of the vane swing cylinders, solved at the velocity level.

Friction of a joint (N·m), magnitude bound as a function of its speed |v| (Stribeck curve):

    τ_f,max(v) = τ_C + (τ_S − τ_C)·exp(−(v / v_S)²)        τ_S static (breakaway) > τ_C Coulomb

plus the viscous part b·v, which the plant integrates with the smooth dynamics. The dry part is a
constraint, not a force law: over one fixed step dt the joints receive the friction impulses λ (N·m·s),
|λ_i| ≤ τ_f,max,i·dt, that bring the velocity v = v_free + M⁻¹λ as close to rest as the bounds allow,

    λ = argmin ½ vᵀ M v   over the box,

(maximal dissipation; ``v_free`` is the velocity after the step without dry friction, M the mass matrix).
Its KKT conditions are Karnopp's model made exact: a joint whose λ_i is inside its bound ends the step at
rest (sticks, v_i = 0 exactly) — so a torque below breakaway never moves it, with no creep and no chatter
at any step size; a joint at its bound slides with friction opposing its motion. A joint at rest at the
start of the step gets the static bound τ_S, a moving one the Stribeck value at its speed: the drop from
static to Coulomb friction as it breaks away is what makes the cylinder crawl under slow position control.

With two joints the box QP is solved exactly: the KKT point is the minimum, so the usual cases are tried
first (both stick, both slide, one sticks while the other slides), else the nine faces of the box.
"""

from __future__ import annotations

import math


def stribeck_bound(static: float, coulomb: float, stribeck_velocity: float, speed: float) -> float:
    """τ_f,max (N·m) at |v| = ``speed`` (rad/s); ``static`` at rest."""
    if speed == 0.0:
        return static
    r = speed / stribeck_velocity
    return coulomb + (static - coulomb) * math.exp(-r * r)


def friction_impulse(m11: float, m12: float, m22: float, v1: float, v2: float,
                     bound1: float, bound2: float) -> tuple[float, float]:
    """Friction impulses (λ1, λ2) in N·m·s for free velocities (v1, v2) rad/s, mass matrix
    [[m11, m12], [m12, m22]] (kg·m², SPD) and impulse bounds |λ_i| ≤ bound_i."""
    # all stick: λ = −M v
    l1 = -(m11 * v1 + m12 * v2)
    l2 = -(m12 * v1 + m22 * v2)
    if abs(l1) <= bound1 and abs(l2) <= bound2:
        return l1, l2
    det = m11 * m22 - m12 * m12
    w11, w12, w22 = m22 / det, -m12 / det, m11 / det  # W = M⁻¹
    # the KKT point is the minimum: try the usual cases before the nine faces of the box
    # both slide, each joint's impulse against its own free motion
    s1 = -math.copysign(bound1, v1)
    s2 = -math.copysign(bound2, v2)
    u1 = v1 + w11 * s1 + w12 * s2
    u2 = v2 + w12 * s1 + w22 * s2
    if u1 * s1 <= 0.0 and u2 * s2 <= 0.0:
        return s1, s2
    # joint 1 sticks, joint 2 slides
    l1 = -(v1 + w12 * s2) / w11
    if abs(l1) <= bound1 and (v2 + w12 * l1 + w22 * s2) * s2 <= 0.0:
        return l1, s2
    # joint 2 sticks, joint 1 slides
    l2 = -(v2 + w12 * s1) / w22
    if abs(l2) <= bound2 and (v1 + w11 * s1 + w12 * l2) * s1 <= 0.0:
        return s1, l2
    return _box_minimum(w11, w12, w22, v1, v2, bound1, bound2)


def _box_minimum(w11: float, w12: float, w22: float, v1: float, v2: float,
                 b1: float, b2: float) -> tuple[float, float]:
    """Exact minimum of ½ (v + Wλ)ᵀ W⁻¹ (v + Wλ) over |λ_i| ≤ b_i: the best feasible candidate of the nine
    faces (each free coordinate at its unconstrained optimum on the face)."""
    best, best_cost = (0.0, 0.0), math.inf
    for f1 in (None, -b1, b1):
        for f2 in (None, -b2, b2):
            if f1 is None and f2 is None:
                # interior: v + Wλ = 0
                det = w11 * w22 - w12 * w12
                l1 = -(w22 * v1 - w12 * v2) / det
                l2 = -(w11 * v2 - w12 * v1) / det
            elif f1 is None:
                l2 = f2
                l1 = -(v1 + w12 * l2) / w11
            elif f2 is None:
                l1 = f1
                l2 = -(v2 + w12 * l1) / w22
            else:
                l1, l2 = f1, f2
            if abs(l1) > b1 * (1.0 + 1e-12) or abs(l2) > b2 * (1.0 + 1e-12):
                continue
            u1 = v1 + w11 * l1 + w12 * l2
            u2 = v2 + w12 * l1 + w22 * l2
            # ½ uᵀ M u with M = W⁻¹
            det = w11 * w22 - w12 * w12
            cost = 0.5 * (w22 * u1 * u1 - 2.0 * w12 * u1 * u2 + w11 * u2 * u2) / det
            if cost < best_cost:
                best, best_cost = (l1, l2), cost
    return best
