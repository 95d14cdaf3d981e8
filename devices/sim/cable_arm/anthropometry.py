"""The patient's arm segments from height and body mass (Winter, "Biomechanics and Motor Control of Human
Movement", 4th ed. 2009, table 4.1; segment lengths as fractions of height from Drillis & Contini, the same
book, fig. 4.1).

| segment          | length            | mass         | centre of mass (from proximal) | radius of gyration (about CoM) |
|------------------|-------------------|--------------|--------------------------------|--------------------------------|
| upper arm        | 0.186 H           | 0.028 M      | 0.436 L                        | 0.322 L                        |
| forearm and hand | 0.146 H (forearm) | 0.022 M      | 0.682 L (L = forearm length)   | 0.468 L                        |
| hand             | 0.108 H           | (in the above) |                              |                                |

The forearm-and-hand segment is measured from the elbow axis to the ulnar styloid (the wrist) in Winter's
table; its centre of mass at 0.682 L already includes the hand. The handle of the robot is gripped at the
centre of the palm, ``GRIP_FRACTION`` = 0.4 of the hand length beyond the wrist (our choice).

Default subject: the PPC paper's participant, 185 cm and 83 kg: upper arm 0.344 m, 2.32 kg, CoM 0.150 m,
I = 0.0285 kg·m²; forearm and hand 0.270 m (elbow to wrist), 1.83 kg, CoM 0.184 m, I = 0.0292 kg·m²;
elbow to grip 0.350 m.
"""

from __future__ import annotations

from dataclasses import dataclass

UPPER_ARM_LENGTH = 0.186  # × height
FOREARM_LENGTH = 0.146  # × height, elbow axis → ulnar styloid
HAND_LENGTH = 0.108  # × height, wrist → fingertip
UPPER_ARM_MASS = 0.028  # × body mass
FOREARM_HAND_MASS = 0.022  # × body mass
UPPER_ARM_COM = 0.436  # × segment length, from the shoulder
FOREARM_HAND_COM = 0.682  # × forearm length, from the elbow
UPPER_ARM_GYRATION = 0.322  # × segment length, about the centre of mass
FOREARM_HAND_GYRATION = 0.468  # × forearm length, about the centre of mass
GRIP_FRACTION = 0.4  # palm centre: this fraction of the hand length beyond the wrist


@dataclass(frozen=True)
class Segment:
    """A rigid body on a joint: mass (kg), com (m, joint → centre of mass along the segment), inertia
    (kg·m², about the centre of mass, for rotation in the plane of motion)."""

    mass: float
    com: float
    inertia: float


@dataclass(frozen=True)
class Subject:
    """height_m (m) and body_mass_kg (kg); defaults: the PPC paper's participant (185 cm, 83 kg)."""

    height_m: float = 1.85
    body_mass_kg: float = 83.0

    def __post_init__(self) -> None:
        if not 1.0 <= self.height_m <= 2.3:
            raise ValueError(f"height_m = {self.height_m} is not a plausible adult height (1.0 … 2.3 m)")
        if not 25.0 <= self.body_mass_kg <= 250.0:
            raise ValueError(f"body_mass_kg = {self.body_mass_kg} is not a plausible adult mass (25 … 250 kg)")

    @property
    def upper_arm_length(self) -> float:
        """Shoulder → elbow (m)."""
        return UPPER_ARM_LENGTH * self.height_m

    @property
    def forearm_length(self) -> float:
        """Elbow → wrist (m)."""
        return FOREARM_LENGTH * self.height_m

    @property
    def forearm_hand_length(self) -> float:
        """Elbow → fingertip (m): the length elbow muscle models scale with."""
        return (FOREARM_LENGTH + HAND_LENGTH) * self.height_m

    @property
    def grip_distance(self) -> float:
        """Elbow → centre of the palm, where the handle is held (m)."""
        return (FOREARM_LENGTH + GRIP_FRACTION * HAND_LENGTH) * self.height_m

    def upper_arm(self) -> Segment:
        length = self.upper_arm_length
        mass = UPPER_ARM_MASS * self.body_mass_kg
        return Segment(mass=mass, com=UPPER_ARM_COM * length, inertia=mass * (UPPER_ARM_GYRATION * length) ** 2)

    def forearm_hand(self) -> Segment:
        length = self.forearm_length
        mass = FOREARM_HAND_MASS * self.body_mass_kg
        return Segment(mass=mass, com=FOREARM_HAND_COM * length,
                       inertia=mass * (FOREARM_HAND_GYRATION * length) ** 2)


def combine(*segments: Segment) -> Segment:
    """One rigid body made of segments on the same joint (parallel-axis theorem about the joint CoM)."""
    mass = sum(s.mass for s in segments)
    com = sum(s.mass * s.com for s in segments) / mass
    inertia = sum(s.inertia + s.mass * (s.com - com) ** 2 for s in segments)
    return Segment(mass=mass, com=com, inertia=inertia)
