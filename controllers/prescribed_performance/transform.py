"""Prescribed performance: the bound and the error transformation (PPC eq. 3-5, 22), per task axis.

Bound: ρ(t) = (ρ_0 − ρ_∞) e^{−k t} + ρ_∞ and ξ = μ ρ; the error e must stay in (−ξ, ξ).

Transformation (erratum, SCIENCE.md §5 copies the paper's eq. 4): the paper prints z = ln((ξ + e)/(ξ − e))
but its own ψ = (ξ² − e²)/ξ, ω = −e ξ̇/(ξ² − e²), eq. 5 (ė = Ψ ż − ω_ψ, ω_ψ = Ψ ω = −e ξ̇/ξ) and its
transformation function e/ρ = μ tanh(z) all belong to

    z = ½ ln((ξ + e)/(ξ − e)) = atanh(e / ξ),       e = ξ tanh z,

for which ż = ė/ψ + ω holds exactly (with the printed ln the derivative is twice that). We implement the
consistent pair; tests/controllers/prescribed_performance check ż against finite differences.

Guard: the transform is singular at |e| = ξ. :func:`transform` evaluates it at e clipped to
±(1 − margin) ξ and reports whether it clipped; nothing it returns is infinite or NaN for finite inputs.
"""

from __future__ import annotations

import math
from typing import NamedTuple


def flexible_rho_inf(delta_0: float, delta_1: float, phi: float) -> float:
    """ρ_∞ = δ_0 + (δ_1 − δ_0) φ (eq. 22), φ clipped to [0, 1]."""
    phi = min(max(phi, 0.0), 1.0)
    return delta_0 + (delta_1 - delta_0) * phi


def bound(rho_0: float, rho_inf: float, k: float, t: float, rho_inf_rate: float = 0.0) -> tuple[float, float, float]:
    """(ρ, ρ̇, ρ̈) at time t (s) for a decay rate k (1/s); rho_inf_rate: ρ̇_∞ when ρ_∞ moves (its own
    second derivative taken as 0: it moves piecewise linearly)."""
    E = math.exp(-k * t)
    rho = (rho_0 - rho_inf) * E + rho_inf
    rho_d = -k * (rho_0 - rho_inf) * E + rho_inf_rate * (1.0 - E)
    rho_dd = k * k * (rho_0 - rho_inf) * E + 2.0 * k * rho_inf_rate * E
    return rho, rho_d, rho_dd


class Transformed(NamedTuple):
    """One axis: e, ė used (clipped e, m and m/s), z, ż (-, 1/s), ψ (m), ψ̇ (m/s), ω (1/s), ω_ψ = ψ ω and its
    rate (m/s, m/s²), clipped: whether |e| had reached (1 − margin) ξ."""

    e: float
    e_dot: float
    z: float
    z_dot: float
    psi: float
    psi_dot: float
    omega: float
    omega_psi: float
    omega_psi_dot: float
    clipped: bool


def transform(e: float, e_dot: float, xi: float, xi_dot: float, xi_ddot: float = 0.0,
              margin: float = 0.02) -> Transformed:
    """z = atanh(e/ξ) and the terms of eq. 4-6 for one axis (ξ > 0, 0 < margin < 1).

    If |e| ≥ (1 − margin) ξ the transform is evaluated at e = ±(1 − margin) ξ, with ė kept (so ż still says
    where the error is heading) and ``clipped`` set."""
    if not xi > 0:
        raise ValueError(f"bound xi = {xi} must be positive")
    limit = (1.0 - margin) * xi
    clipped = not abs(e) < limit
    if clipped:
        e = math.copysign(limit, e)
    r = e / xi
    z = math.atanh(r)
    den = xi * xi - e * e  # > 0
    psi = den / xi
    omega = -e * xi_dot / den
    z_dot = e_dot / psi + omega
    psi_dot = xi_dot * (1.0 + r * r) - 2.0 * r * e_dot
    omega_psi = -r * xi_dot
    omega_psi_dot = -(e_dot * xi_dot + e * xi_ddot) / xi + e * xi_dot * xi_dot / (xi * xi)
    return Transformed(e, e_dot, z, z_dot, psi, psi_dot, omega, omega_psi, omega_psi_dot, clipped)


def inverse(z: float, xi: float) -> float:
    """e = ξ tanh z: the error a transformed error stands for (always inside (−ξ, ξ))."""
    return xi * math.tanh(z)
