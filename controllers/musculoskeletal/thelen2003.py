"""Thelen (2003) Hill-type muscle-tendon unit: normalised curves and static equilibrium.

Source: D. G. Thelen, "Adjustment of muscle mechanics model parameters to simulate dynamic contractions in
older adults", J. Biomech. Eng. 125:70-77, 2003 (young-adult values), as used by OpenSim's Thelen2003Muscle.

Normalised quantities: fibre length l~ = l_m / l_o, tendon strain eps = (l_t - l_ts) / l_ts, forces / F_o.
Pure math (no numpy) in the scalar paths: the elbow model calls them at ~50 Hz and numpy's per-call overhead
would dominate for scalars.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

# Thelen (2003) constants, young adults.
GAMMA_ACTIVE = 0.45  # width of the active force-length Gaussian
K_PASSIVE = 5.0  # passive exponential shape factor
STRAIN_PASSIVE_AT_FO = 0.6  # fibre strain at which passive force equals F_o
STRAIN_TENDON_AT_FO = 0.04  # tendon strain at F_o
K_TOE = 3.0
F_TOE = 0.33  # normalised force at the end of the tendon toe region
EPS_TOE = 0.609 * STRAIN_TENDON_AT_FO
K_LIN = 1.712 / STRAIN_TENDON_AT_FO
AF = 0.25  # force-velocity shape factor
FLEN = 1.4  # maximum normalised eccentric force
VMAX = 10.0  # maximum contraction velocity, optimal fibre lengths per second

_EXP_KPE_M1 = math.expm1(K_PASSIVE)
_EXP_KTOE_M1 = math.expm1(K_TOE)


def active_force_length(l_norm: float) -> float:
    """f_a(l~) = exp(-(l~ - 1)^2 / gamma), gamma = 0.45 (dimensionless, peak 1 at l~ = 1)."""
    d = l_norm - 1.0
    return math.exp(-d * d / GAMMA_ACTIVE)


def passive_force_length(l_norm: float) -> float:
    """f_p(l~) = (exp(k_PE (l~ - 1) / eps0_M) - 1) / (exp(k_PE) - 1) for l~ > 1, else 0.

    Thelen's formula turns negative below l~ = 1; a slack parallel element pushes nothing, so it is clamped
    (as OpenSim does). f_p(1.6) = 1.
    """
    if l_norm <= 1.0:
        return 0.0
    return math.expm1(K_PASSIVE * (l_norm - 1.0) / STRAIN_PASSIVE_AT_FO) / _EXP_KPE_M1


def tendon_force_length(strain: float) -> float:
    """Normalised tendon force f_T(eps): exponential toe up to eps_toe = 0.609 eps0, then linear; 0 if slack.

    f_T(eps0 = 0.04) ~= 1 (1.003 with Thelen's rounded constants).
    """
    if strain <= 0.0:
        return 0.0
    if strain <= EPS_TOE:
        return F_TOE / _EXP_KTOE_M1 * math.expm1(K_TOE * strain / EPS_TOE)
    return K_LIN * (strain - EPS_TOE) + F_TOE


def tendon_strain_from_force(f_norm: float) -> float:
    """Inverse of :func:`tendon_force_length` (strain for a normalised tendon force >= 0)."""
    if f_norm <= 0.0:
        return 0.0
    if f_norm <= F_TOE:
        return EPS_TOE / K_TOE * math.log1p(f_norm * _EXP_KTOE_M1 / F_TOE)
    return EPS_TOE + (f_norm - F_TOE) / K_LIN


def force_velocity(v_norm: float) -> float:
    """Force-velocity multiplier f_v for a fibre velocity normalised by the maximum velocity.

    v_norm = v_m / (vmax_eff * l_o), vmax_eff = (0.25 + 0.75 a) * 10 /s (Thelen's activation-scaled
    maximum), shortening negative. This is Thelen's eq. (6) (velocity from force) solved for the force:
    concentric f_v = (1 + v) / (1 - v / Af) on [-1, 0] (0 at v = -1); eccentric
    f_v = (c Flen + Flen - 1) / (Flen - 1 + c), c = (2 + 2/Af) v, rising to Flen. Dimensionless.
    """
    if v_norm <= -1.0:
        return 0.0
    if v_norm <= 0.0:
        return (1.0 + v_norm) / (1.0 - v_norm / AF)
    c = (2.0 + 2.0 / AF) * v_norm
    return (c * FLEN + FLEN - 1.0) / (FLEN - 1.0 + c)


@dataclass(frozen=True)
class MuscleEquilibrium:
    """Static equilibrium of one MTU (SI units).

    fiber_length (m), normalized_fiber_length (-), pennation_angle (rad), tendon_length (m),
    tendon_strain (-), tendon_force (N), active_fiber_force (N, along the fibre), passive_fiber_force (N),
    converged: False when no force balance exists in the admissible fibre range (the MTU is shorter than
    tendon slack plus a minimal fibre, or so long that the result sits on the lower bound).
    """

    fiber_length: float
    normalized_fiber_length: float
    pennation_angle: float
    tendon_length: float
    tendon_strain: float
    tendon_force: float
    active_fiber_force: float
    passive_fiber_force: float
    converged: bool = True


@dataclass(frozen=True)
class Thelen2003Muscle:
    """One Thelen (2003) MTU with a compliant tendon and constant-thickness pennation.

    max_isometric_force F_o (N), optimal_fiber_length l_o (m), tendon_slack_length l_ts (m),
    pennation_angle phi_o (rad, at l_o). Geometry: l_mt = l_t + l_m cos(phi), l_m sin(phi) = l_o sin(phi_o).
    """

    max_isometric_force: float
    optimal_fiber_length: float
    tendon_slack_length: float
    pennation_angle: float = 0.0

    def __post_init__(self) -> None:
        if not (self.max_isometric_force > 0 and self.optimal_fiber_length > 0 and self.tendon_slack_length > 0):
            raise ValueError("F_o, l_o and l_ts must be positive")
        if not 0.0 <= self.pennation_angle < math.pi / 2:
            raise ValueError("pennation_angle must be in [0, pi/2) rad")

    @property
    def _thickness(self) -> float:
        return self.optimal_fiber_length * math.sin(self.pennation_angle)

    def _along(self, fiber_length: float) -> float:
        """Fibre length projected on the MTU line, l_m cos(phi) (m)."""
        w = self._thickness
        return math.sqrt(max(fiber_length * fiber_length - w * w, 0.0))

    def _state(self, activation: float, mtu_length: float, fiber_length: float, converged: bool) -> MuscleEquilibrium:
        along = self._along(fiber_length)
        cos_phi = along / fiber_length
        l_norm = fiber_length / self.optimal_fiber_length
        l_t = mtu_length - along
        strain = l_t / self.tendon_slack_length - 1.0
        f_o = self.max_isometric_force
        return MuscleEquilibrium(
            fiber_length=fiber_length,
            normalized_fiber_length=l_norm,
            pennation_angle=math.acos(min(cos_phi, 1.0)),
            tendon_length=l_t,
            tendon_strain=strain,
            tendon_force=f_o * tendon_force_length(strain),
            active_fiber_force=f_o * activation * active_force_length(l_norm),
            passive_fiber_force=f_o * passive_force_length(l_norm),
            converged=converged,
        )

    def equilibrium(self, activation: float, mtu_length: float, *, rigid_tendon: bool = False) -> MuscleEquilibrium:
        """Fibre length and forces where tendon force equals fibre force along the tendon (f_v = 1, static).

        activation a in [0, 1] (-), mtu_length l_mt (m). Compliant tendon: brentq on the force balance
        R(l_m) = F_o f_T(eps) - F_o (a f_a + f_p) cos(phi) over l_m from a minimal fibre (0.05 l_o) up to the
        length at which the tendon is slack (R <= 0 there, R > 0 at the lower end whenever a balance exists).
        rigid_tendon=True is the fast path: l_t = l_ts, tendon force = fibre force along the tendon.
        """
        a = min(max(float(activation), 0.0), 1.0)
        l_mt = float(mtu_length)
        l_o, l_ts, w = self.optimal_fiber_length, self.tendon_slack_length, self._thickness
        l_lo = math.sqrt(w * w + (0.05 * l_o) ** 2)
        if rigid_tendon:
            along = max(l_mt - l_ts, self._along(l_lo))
            l_m = math.sqrt(along * along + w * w)
            st = self._state(a, l_mt, l_m, True)
            force = (st.active_fiber_force + st.passive_fiber_force) * along / l_m
            return MuscleEquilibrium(
                st.fiber_length, st.normalized_fiber_length, st.pennation_angle, l_ts, 0.0, force,
                st.active_fiber_force, st.passive_fiber_force, l_mt - l_ts >= self._along(l_lo),
            )
        along_hi = l_mt - l_ts  # fibre projection with a slack tendon
        if along_hi <= self._along(l_lo):
            return self._state(a, l_mt, l_lo, False)  # MTU shorter than slack tendon + minimal fibre
        l_hi = math.sqrt(along_hi * along_hi + w * w)

        def residual(l_m: float) -> float:
            along = math.sqrt(max(l_m * l_m - w * w, 0.0))
            l_norm = l_m / l_o
            f_t = tendon_force_length((l_mt - along) / l_ts - 1.0)
            return f_t - (a * active_force_length(l_norm) + passive_force_length(l_norm)) * along / l_m

        r_hi = residual(l_hi)
        if r_hi >= 0.0:  # no fibre force at tendon slack: slack equilibrium
            return self._state(a, l_mt, l_hi, True)
        # Tighter lower end: the fibre can pull at most F_o (a + f_p(l_hi)) along the tendon, so the tendon
        # stretches at most by the strain of that force; at that fibre length R >= 0.
        along_lo = along_hi - l_ts * tendon_strain_from_force(a + passive_force_length(l_hi / l_o))
        if along_lo > self._along(l_lo):
            l_lo = math.sqrt(along_lo * along_lo + w * w)
        elif residual(l_lo) <= 0.0:
            return self._state(a, l_mt, l_lo, False)
        l_m = brentq(residual, l_lo, l_hi, xtol=1e-9 * l_o, rtol=1e-12)
        return self._state(a, l_mt, l_m, True)

    def activation_for_force(self, tendon_force: float, mtu_length: float) -> float:
        """Activation (unclipped, may fall outside [0, 1]) giving this static tendon force (N) at l_mt (m).

        The inverse of :meth:`equilibrium`, analytic: tendon strain from f_T^-1, fibre length from the
        geometry, then a = (F_T / (F_o cos phi) - f_p) / f_a. Used for inverse-dynamics simulations.
        """
        f_o, l_o, l_ts, w = self.max_isometric_force, self.optimal_fiber_length, self.tendon_slack_length, self._thickness
        l_t = l_ts * (1.0 + tendon_strain_from_force(max(tendon_force, 0.0) / f_o))
        along = mtu_length - l_t
        if along <= 0.0:
            raise ValueError("MTU too short for this tendon force")
        l_m = math.sqrt(along * along + w * w)
        l_norm = l_m / l_o
        return (tendon_force / f_o * l_m / along - passive_force_length(l_norm)) / active_force_length(l_norm)
