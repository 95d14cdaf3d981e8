"""What the 3D view draws, computed from telemetry samples: pure functions, no viser.

The viewer's frame is in metres with +z up. The two planar robots keep their devices' own kinematics
(the same the laws use, ``controllers.stiffness_mapping.arm`` and ``controllers.prescribed_performance.arm``)
and are placed in it like this:

- ``end_effector`` (stiffness mapping), a horizontal plane: origin at the shoulder joint axis, q1 the
  upper link's angle from x, q2 the forearm link's angle from the upper link, both counter-clockwise;
  elbow = L1 (cos q1, sin q1), handle = elbow + L2 (cos(q1 + q2), sin(q1 + q2)). The robot's (x, y) is
  the viewer's (x, y, 0): the table top seen from above.
- ``cable_arm`` (prescribed performance), the sagittal plane: origin at the shoulder, x forward, y up, q1
  shoulder flexion from hanging, q2 elbow flexion; elbow = l1 (sin q1, −cos q1), handle = elbow +
  l2 (sin(q1 + q2), −cos(q1 + q2)). The robot's (x, y) is the viewer's (x, 0, y), the plane in which the
  elbow exoskeleton's forearm turns too.

Link lengths come from the session's parameters, else the device's ``info.model``, else the law's
defaults — the order in which the runtime's bindings fill the law's arm model (``fill_model``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from devices.protocol.columns import mode_name

RGB = tuple[int, int, int]

MODE_COLOURS: dict[str, RGB] = {  # RGB 0–255, the dashboard's mode colours (frontend/src/modes.ts)
    "patient_in_charge": (35, 122, 53),
    "cooperation": (240, 162, 2),
    "robot_in_charge": (214, 59, 59),
    "": (154, 165, 177),
}
PVSED_STIFFNESS_RANGE = (16.95, 119.49)  # N·m/rad, the PVSED's VSA range, for the joint's size and colour

# controller → (device plane, names of the link lengths in the law's parameters and the device's model)
PLANAR_CONTROLLERS: dict[str, tuple[Literal["horizontal", "sagittal"], tuple[str, str]]] = {
    "stiffness_mapping": ("horizontal", ("L1", "L2")),
    "prescribed_performance": ("sagittal", ("l1", "l2")),
}


def mode_colour(code: float) -> RGB:
    return MODE_COLOURS.get(mode_name(code), MODE_COLOURS[""])


def stiffness_colour(share: float) -> RGB:
    """Grey-blue when compliant, red when at the top of the law's range (share 0 … 1)."""
    share = min(max(share, 0.0), 1.0) if math.isfinite(share) else 0.0
    return int(120 + 135 * share), int(160 - 110 * share), int(160 - 110 * share)


def stiffness_size(share: float) -> float:
    """Scale of a joint sphere: 0.7 compliant … 1.6 at the top of the law's range."""
    share = min(max(share, 0.0), 1.0) if math.isfinite(share) else 0.0
    return 0.7 + 0.9 * share


@dataclass(frozen=True)
class PlanarArm:
    """A two-link arm in its device's plane (module docstring); l1, l2 in m."""

    plane: Literal["horizontal", "sagittal"]
    l1: float
    l2: float

    def elbow_xy(self, q1: float, q2: float) -> tuple[float, float]:
        if self.plane == "horizontal":
            return self.l1 * math.cos(q1), self.l1 * math.sin(q1)
        return self.l1 * math.sin(q1), -self.l1 * math.cos(q1)

    def hand_xy(self, q1: float, q2: float) -> tuple[float, float]:
        ex, ey = self.elbow_xy(q1, q2)
        a = q1 + q2
        if self.plane == "horizontal":
            return ex + self.l2 * math.cos(a), ey + self.l2 * math.sin(a)
        return ex + self.l2 * math.sin(a), ey - self.l2 * math.cos(a)

    def to_view(self, xy) -> np.ndarray:
        """Device-plane points (…, 2) → viewer points (…, 3)."""
        xy = np.asarray(xy, dtype=float)
        out = np.zeros(xy.shape[:-1] + (3,))
        out[..., 0] = xy[..., 0]
        out[..., 1 if self.plane == "horizontal" else 2] = xy[..., 1]
        return out

    def joints(self, q1: float, q2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Shoulder, elbow and hand in the viewer's frame."""
        return np.zeros(3), self.to_view(self.elbow_xy(q1, q2)), self.to_view(self.hand_xy(q1, q2))


@dataclass(frozen=True)
class StiffnessRange:
    """The applied stiffness's range per axis (the law's floor and ceiling), for the size and colour."""

    low: tuple[float, ...]
    high: tuple[float, ...]
    unit: str

    def share(self, values) -> float:
        """Mean over the axes of where each value sits in its range (0 … 1); NaN without any value."""
        shares = [min(max((v - lo) / (hi - lo), 0.0), 1.0) for v, lo, hi in zip(values, self.low, self.high)
                  if math.isfinite(v) and hi > lo]
        return sum(shares) / len(shares) if shares else math.nan


def _law_params(controller: str, values: Mapping[str, Any]) -> Any:
    from controllers.registry import REGISTRY

    return REGISTRY[controller].make_params(dict(values))


def planar_setup(controller: str, session_params: Mapping[str, Any] | None,
                 device_model: Mapping[str, Any] | None) -> tuple[PlanarArm, StiffnessRange]:
    """The arm and the stiffness range a 2-DOF session's view uses: the law's own parameters, with the link
    lengths filled from the device's model where the session did not set them (as the runtime does)."""
    plane, names = PLANAR_CONTROLLERS[controller]
    given = dict(session_params or {})
    values = dict(given)
    for name in names:
        if name not in values and device_model and isinstance(device_model.get(name), (int, float)):
            values[name] = float(device_model[name])
    for attempt in (values, given):  # a device model the law refuses: the session's own values, else defaults
        try:
            params = _law_params(controller, attempt)
            break
        except ValueError:
            continue
    else:
        params = _law_params(controller, {})
    arm = params.arm
    l1, l2 = (float(getattr(arm, name)) for name in names)
    if controller == "stiffness_mapping":
        scale = StiffnessRange((params.K_d_floor,) * 2, (params.k_max,) * 2, "N/m")
    else:
        scale = StiffnessRange((params.K_d_x, params.K_d_y), (params.K_d_x + params.K_a_max,
                                                              params.K_d_y + params.K_a_max), "N·m")
    return PlanarArm(plane, l1, l2), scale


def _finite(sample: Mapping[str, float], *names: str) -> tuple[float, ...] | None:
    values = tuple(float(sample.get(name, math.nan)) for name in names)
    return values if all(math.isfinite(v) for v in values) else None


@dataclass(frozen=True)
class PlanarPose:
    """One frame of the 2-DOF view, in the viewer's frame (None: not in the sample, leave as drawn)."""

    elbow: np.ndarray | None
    hand: np.ndarray | None
    ghost_elbow: np.ndarray | None  # the reference (desired) posture
    ghost_hand: np.ndarray | None
    target: np.ndarray | None  # the desired hand position
    bound: tuple[float, float] | None  # PPC's ±bound along the device's x and y (m)
    stiffness_share: float  # 0 … 1 of the law's range, NaN unknown
    mode: str  # "" before the first mode
    info: str  # the label next to the hand


def hand_point(arm: PlanarArm, sample: Mapping[str, float], reference: bool = False) -> tuple[float, float] | None:
    """The (desired) hand position in the device's plane: the recorded x, y (x_ref, y_ref), else the forward
    kinematics of the recorded (reference) joint angles."""
    suffix = "_ref" if reference else ""
    xy = _finite(sample, f"x{suffix}", f"y{suffix}")
    if xy is not None:
        return xy
    q = _finite(sample, f"q{suffix}_0", f"q{suffix}_1")
    return arm.hand_xy(*q) if q is not None else None


def planar_pose(arm: PlanarArm, scale: StiffnessRange, sample: Mapping[str, float]) -> PlanarPose:
    q = _finite(sample, "q_0", "q_1")
    q_ref = _finite(sample, "q_ref_0", "q_ref_1")
    elbow = hand = ghost_elbow = ghost_hand = None
    if q is not None:
        _, elbow, hand = arm.joints(*q)
    if q_ref is not None:
        _, ghost_elbow, ghost_hand = arm.joints(*q_ref)
    target_xy = hand_point(arm, sample, reference=True)
    stiffness = (float(sample.get("stiffness_0", math.nan)), float(sample.get("stiffness_1", math.nan)))
    bound = _finite(sample, "bound_0", "bound_1")
    parts = []
    if all(math.isfinite(k) for k in stiffness):
        parts.append(f"stiffness {stiffness[0]:.0f} · {stiffness[1]:.0f} {scale.unit}")
    jsi = float(sample.get("jsi_0", math.nan))
    if math.isfinite(jsi):
        parts.append(f"φ {jsi:.2f}")
    if bound is not None:
        parts.append(f"bound ±{bound[0] * 1000:.0f} mm" if abs(bound[0] - bound[1]) < 5e-4
                     else f"bound ±{bound[0] * 1000:.0f} · {bound[1] * 1000:.0f} mm")
    return PlanarPose(elbow, hand, ghost_elbow, ghost_hand,
                      arm.to_view(target_xy) if target_xy is not None else None,
                      (bound[0], bound[1]) if bound is not None else None, scale.share(stiffness),
                      mode_name(float(sample.get("mode", math.nan))), "\n".join(parts))


def link_pose(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(wxyz, centre, length) of a +Z cylinder from point a to point b."""
    d = np.asarray(b, float) - np.asarray(a, float)
    length = float(np.linalg.norm(d))
    centre = (np.asarray(a, float) + np.asarray(b, float)) / 2
    if length < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0]), centre, 0.0
    u = d / length
    if u[2] < -1 + 1e-12:  # straight down: half a turn about x
        return np.array([0.0, 1.0, 0.0, 0.0]), centre, length
    q = np.array([1.0 + u[2], -u[1], u[0], 0.0])  # the shortest rotation taking +Z onto u
    return q / np.linalg.norm(q), centre, length


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """Points (N, 3) → segments (N − 1, 2, 3) joining them in order; non-finite points break the line."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(points) < 2:
        return np.zeros((0, 2, 3))
    segments = np.stack([points[:-1], points[1:]], axis=1)
    return segments[np.isfinite(segments).all(axis=(1, 2))]


def rectangle_segments(arm: PlanarArm, centre_xy, half: tuple[float, float]) -> np.ndarray:
    """The four sides (4, 2, 3) of the box centre ± half in the device's plane (PPC's bound)."""
    cx, cy = centre_xy
    hx, hy = half
    corners = np.array([(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy),
                        (cx - hx, cy - hy)])
    return polyline_segments(arm.to_view(corners))


def path_points(arm: PlanarArm, series: Mapping[str, np.ndarray], reference: bool = False) -> np.ndarray:
    """The (desired) hand's path (N, 2) in the device's plane from columns of samples, as ``hand_point``."""
    suffix = "_ref" if reference else ""
    x, y = series.get(f"x{suffix}"), series.get(f"y{suffix}")
    if x is not None and y is not None:
        return np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    q1, q2 = series.get(f"q{suffix}_0"), series.get(f"q{suffix}_1")
    if q1 is None or q2 is None:
        return np.zeros((0, 2))
    return np.array([arm.hand_xy(a, b) for a, b in zip(np.asarray(q1, float), np.asarray(q2, float))]).reshape(-1, 2)
