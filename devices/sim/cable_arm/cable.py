"""The cable transmission of one joint: a motor at the base drives the joint pulley through an antagonistic
pair of pretensioned cables (a closed capstan loop), like the cable-driven arm of the PPC paper.

Quantities at the joint side (the motor's angle, inertia and torque reflected through the capstan ratio):
deflection Δ = θ_m − q (rad), its rate Δ̇ (rad/s). Each strand is a spring that can only pull; the flexing
strand stretches with Δ, the extending one shortens:

    s   = (K Δ + D Δ̇) / (2 r)                 (N; K, D: joint stiffness and damping with both strands taut)
    T_f = max(0, T0 + s),   T_e = max(0, T0 − s)
    τ_c = r (T_f − T_e)                        (N·m, on the joint in the flexing direction; −τ_c on the motor)

So τ_c = K Δ + D Δ̇ while both strands are taut (|τ_c| < 2 r T0); beyond, one strand goes slack, the other
carries the whole torque and the transmission is half as stiff. Tensions are never negative by construction
and the elastic part is conservative: strain energy (T_f² + T_e²)/(2k) with strand stiffness k = K/(2r²)
(damping excluded).

Cable friction: the strands run over idler pulleys, so the Coulomb friction the motor side feels grows with
the tension: τ_f = c0 + μ r (T_f + T_e) (N·m), plus viscous B θ̇_m. With the default pretension this is
0.34 N·m at the shoulder and 0.18 N·m at the elbow.

Defaults (our choice; the paper does not give its robot's drive): shoulder pulley r = 0.06 m, pretension
200 N (slack above 24 N·m), elbow r = 0.04 m, 150 N (slack above 12 N·m); strand stiffness 2.5·10⁵ N/m
(a 1.5 mm steel cable of about 0.5 m free length) → K = 1800 and 800 N·m/rad; motor inertia reflected to
the joint 0.03 and 0.015 kg·m² (a rotor of ≈ 1.3·10⁻⁴ kg·m² through a 15:1 capstan); D for a damping ratio
of about 0.1 of the motor-on-cable mode (≈ 39 Hz shoulder, ≈ 37 Hz elbow).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CableDrive:
    """One joint's motor and cable loop, joint-side SI units.

    stiffness K (N·m/rad), damping D (N·m·s/rad), pulley_radius r (m), pretension T0 (N),
    motor_inertia J_m (kg·m²), motor_damping B_m (N·m·s/rad), coulomb c0 (N·m),
    tension_friction μ (friction torque per unit r·(T_f + T_e), dimensionless).
    """

    stiffness: float = 1800.0
    damping: float = 1.5
    pulley_radius: float = 0.06
    pretension: float = 200.0
    motor_inertia: float = 0.03
    motor_damping: float = 0.05
    coulomb: float = 0.1
    tension_friction: float = 0.01

    def __post_init__(self) -> None:
        for name in ("stiffness", "pulley_radius", "motor_inertia"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be positive")
        for name in ("damping", "pretension", "motor_damping", "coulomb", "tension_friction"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be ≥ 0")

    @property
    def strand_stiffness(self) -> float:
        """k = K / (2 r²) in N/m."""
        return self.stiffness / (2.0 * self.pulley_radius**2)

    @property
    def slack_torque(self) -> float:
        """|τ_c| (N·m) above which one strand goes slack: 2 r T0."""
        return 2.0 * self.pulley_radius * self.pretension


SHOULDER_DRIVE = CableDrive()
ELBOW_DRIVE = CableDrive(stiffness=800.0, damping=0.7, pulley_radius=0.04, pretension=150.0,
                         motor_inertia=0.015, motor_damping=0.03, coulomb=0.06, tension_friction=0.01)


def tensions(d: CableDrive, deflection: float, rate: float) -> tuple[float, float]:
    """(T_f, T_e) in N, both ≥ 0, for a deflection θ_m − q (rad) changing at ``rate`` (rad/s)."""
    s = (d.stiffness * deflection + d.damping * rate) / (2.0 * d.pulley_radius)
    return max(0.0, d.pretension + s), max(0.0, d.pretension - s)


def torque(d: CableDrive, t_flex: float, t_ext: float) -> float:
    """τ_c = r (T_f − T_e) in N·m, on the joint (flexing positive)."""
    return d.pulley_radius * (t_flex - t_ext)


def friction_level(d: CableDrive, t_flex: float, t_ext: float) -> float:
    """Coulomb friction on the motor side (N·m): c0 + μ r (T_f + T_e)."""
    return d.coulomb + d.tension_friction * d.pulley_radius * (t_flex + t_ext)


def strain_energy(d: CableDrive, deflection: float) -> float:
    """Elastic energy of both strands (J), including the pretension's: (T_f² + T_e²) / (2k)."""
    t_flex, t_ext = tensions(d, deflection, 0.0)
    return (t_flex * t_flex + t_ext * t_ext) / (2.0 * d.strand_stiffness)


def deflection_for(d: CableDrive, tau: float) -> float:
    """The static deflection θ_m − q (rad) at which the cables transmit ``tau`` (N·m)."""
    limit = d.slack_torque
    if abs(tau) <= limit:
        return tau / d.stiffness
    # one strand slack: τ = ±r T0 + K Δ / 2
    sign = 1.0 if tau > 0 else -1.0
    return sign * 2.0 * (abs(tau) - d.pulley_radius * d.pretension) / d.stiffness
