"""The scenes of one viewer (``client.scene``): thin viser calls around ``backend.viewer.geometry``.

- ``ElbowScene`` (pvsed, TPI): the elbow at the origin, the upper arm hanging along +Z above it; the
  forearm turns in the x–z plane, θ = 0 hanging down (−Z) and flexion towards +X. Healthy-arm ghost,
  affected forearm, exoskeleton link in the colour of the assistance mode, the elbow joint growing and
  reddening with the applied stiffness.
- ``PlanarArmScene`` (end_effector and cable_arm): the two links (shoulder, elbow, handle) in the colour of
  the mode, the reference posture as a pale ghost, the desired hand position and path in blue, the hand's
  recent trail, the handle growing and reddening with the applied stiffness; for the prescribed-performance
  law the ±bound around the desired position.

Both take a sample (column name → value, ``devices/protocol/columns.py``) in ``show``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import viser

from backend.viewer.geometry import (
    MODE_COLOURS,
    PVSED_STIFFNESS_RANGE,
    PlanarArm,
    StiffnessRange,
    link_pose,
    path_points,
    planar_pose,
    polyline_segments,
    rectangle_segments,
    stiffness_colour,
    stiffness_size,
)
from devices.protocol.columns import mode_name

UPPER_ARM_M = 0.30  # drawn when the patient's height is not known
FOREARM_M = 0.30  # the exoskeleton's link; the patient's forearm when its length is not known
UPPER_ARM_PER_HEIGHT = 0.186  # shoulder–elbow over body height (Winter, Biomechanics and Motor Control of Human Movement)
GHOST_COLOUR = (140, 180, 255)
REFERENCE_COLOUR = (60, 110, 230)
TRAIL_COLOUR = (70, 70, 80)
BOUND_COLOUR = (150, 90, 200)
JOINT_COLOUR = (85, 85, 95)
PVSED_STIFFNESS = StiffnessRange((PVSED_STIFFNESS_RANGE[0],), (PVSED_STIFFNESS_RANGE[1],), "N·m/rad")
NO_SEGMENTS = np.zeros((1, 2, 3))  # viser wants at least one segment: a zero-length one draws nothing


def _about_y(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0])


def forearm_pose(theta: float, length: float = FOREARM_M, offset_y: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(wxyz, position) of a +Z cylinder of ``length`` from the elbow along the forearm at angle ``theta``."""
    direction = np.array([math.sin(theta), 0.0, -math.cos(theta)])
    return _about_y(math.pi - theta), direction * length / 2 + np.array([0.0, offset_y, 0.0])


class ElbowScene:
    """The 1-DOF elbow exoskeleton (pvsed). ``forearm_m`` (elbow to fingertip) and ``height_m``, the patient's
    (m), size the arms: the upper arm ``UPPER_ARM_PER_HEIGHT`` of the height; None draws the defaults."""

    def __init__(self, scene: viser.SceneApi, title: str, forearm_m: float | None = None,
                 height_m: float | None = None):
        self.scene = scene
        self.forearm_m = forearm_m if forearm_m and math.isfinite(forearm_m) and forearm_m > 0 else FOREARM_M
        upper_m = UPPER_ARM_PER_HEIGHT * height_m if height_m and math.isfinite(height_m) and height_m > 0 \
            else UPPER_ARM_M
        scene.set_up_direction("+z")
        scene.add_cylinder("/arm/upper", radius=0.035, height=upper_m, color=(200, 170, 150),
                           position=(0.0, 0.0, upper_m / 2))
        wxyz, position = forearm_pose(0.0, self.forearm_m)
        self.ghost = scene.add_cylinder("/arm/healthy_ghost", radius=0.03, height=self.forearm_m, color=GHOST_COLOUR,
                                        opacity=0.35, wxyz=wxyz, position=position)
        self.forearm = scene.add_cylinder("/arm/affected_forearm", radius=0.03, height=self.forearm_m,
                                          color=(220, 180, 160), wxyz=wxyz, position=position)
        wxyz, position = forearm_pose(0.0, offset_y=-0.05)
        self.link = scene.add_box("/arm/exoskeleton_link", dimensions=(0.02, 0.02, FOREARM_M),
                                  color=MODE_COLOURS[""], wxyz=wxyz, position=position)
        self.joint = scene.add_icosphere("/arm/elbow_joint", radius=0.045, color=(160, 160, 160))
        self.label = scene.add_label("/arm/mode_label", text=title, position=(0.0, 0.0, upper_m + 0.08))
        self.mode: str | None = None

    def show(self, sample: Mapping[str, float]) -> None:
        theta_ref, theta = sample.get("q_ref_0", math.nan), sample.get("q_0", math.nan)
        stiffness = sample.get("stiffness_measured_0", math.nan)
        if not math.isfinite(stiffness):
            stiffness = sample.get("stiffness_0", math.nan)
        if math.isfinite(theta_ref):
            self.ghost.wxyz, self.ghost.position = forearm_pose(theta_ref, self.forearm_m)
        if math.isfinite(theta):
            self.forearm.wxyz, self.forearm.position = forearm_pose(theta, self.forearm_m)
            self.link.wxyz, self.link.position = forearm_pose(theta, offset_y=-0.05)
        if math.isfinite(stiffness):
            share = PVSED_STIFFNESS.share((stiffness,))
            self.joint.scale = stiffness_size(share)
            self.joint.color = stiffness_colour(share)
        mode = mode_name(sample.get("mode", math.nan))
        if mode != self.mode and (mode or self.mode is None):
            self.mode = mode
            self.link.color = MODE_COLOURS.get(mode, MODE_COLOURS[""])
            self.label.text = mode.replace("_", " ") or "waiting"

    def show_trails(self, reference: Mapping[str, np.ndarray] | None, hand: Mapping[str, np.ndarray]) -> None:
        """The elbow has no hand path to draw."""


class PlanarArmScene:
    """A 2-DOF planar robot (end_effector in the horizontal plane, cable_arm in the sagittal plane)."""

    LINK_RADIUS = 0.016
    JOINT_RADIUS = 0.021
    HAND_RADIUS = 0.032

    def __init__(self, scene: viser.SceneApi, arm: PlanarArm, scale: StiffnessRange, title: str):
        self.scene, self.arm, self.scale = scene, arm, scale
        scene.set_up_direction("+z")
        reach = arm.l1 + arm.l2
        grid = dict(cell_size=0.1, section_size=0.5, cell_color=(225, 225, 228), section_color=(190, 190, 196))
        if arm.plane == "horizontal":  # the table top, just below the links; 10 cm squares
            scene.add_grid("/arm2/table", width=2 * reach, height=2 * reach, plane="xy",
                           position=(0.0, 0.5 * reach, -0.04), **grid)
        else:  # a wall behind the arm's plane; 10 cm squares
            scene.add_grid("/arm2/wall", width=2 * reach, height=1.6 * reach, plane="xz",
                           position=(0.4 * reach, 0.1, -0.4 * reach), **grid)
        self.shoulder = scene.add_icosphere("/arm2/shoulder", radius=self.JOINT_RADIUS, color=JOINT_COLOUR)
        scene.add_label("/arm2/shoulder_label", text="shoulder", position=(-0.03, 0.0, 0.03), anchor="bottom-right")
        self.ghost_upper = self._link("/arm2/ghost/upper", arm.l1, GHOST_COLOUR, 0.35, 0.8)
        self.ghost_fore = self._link("/arm2/ghost/fore", arm.l2, GHOST_COLOUR, 0.35, 0.8)
        self.ghost_hand = scene.add_icosphere("/arm2/ghost/hand", radius=self.HAND_RADIUS * 0.8, color=GHOST_COLOUR,
                                              opacity=0.35)
        self.upper = self._link("/arm2/upper", arm.l1, MODE_COLOURS[""], None, 1.0)
        self.fore = self._link("/arm2/fore", arm.l2, MODE_COLOURS[""], None, 1.0)
        self.elbow = scene.add_icosphere("/arm2/elbow", radius=self.JOINT_RADIUS, color=JOINT_COLOUR)
        self.hand = scene.add_icosphere("/arm2/hand", radius=self.HAND_RADIUS, color=stiffness_colour(0.0))
        self.target = scene.add_icosphere("/arm2/target", radius=0.014, color=REFERENCE_COLOUR)
        self.reference_path = scene.add_line_segments("/arm2/reference_path", NO_SEGMENTS, REFERENCE_COLOUR,
                                                      thickness=2.0, thickness_units="screen")
        self.hand_trail = scene.add_line_segments("/arm2/hand_trail", NO_SEGMENTS, TRAIL_COLOUR, thickness=3.0,
                                                  thickness_units="screen")
        self.bound = scene.add_line_segments("/arm2/bound", NO_SEGMENTS, BOUND_COLOUR, thickness=2.5,
                                             thickness_units="screen", visible=False)
        above = (0.0, 0.0, 0.12) if arm.plane == "sagittal" else (-0.6 * reach, 0.0, 0.1)
        self.label = scene.add_label("/arm2/mode_label", text=title, position=above)
        self.info = scene.add_label("/arm2/info_label", text="", position=(0.0, 0.0, 0.0), anchor="top-left")
        self.mode: str | None = None
        self.show({})

    def _link(self, name: str, length: float, colour, opacity: float | None, thickness: float):
        return self.scene.add_cylinder(name, radius=self.LINK_RADIUS * thickness, height=length, color=colour,
                                       opacity=opacity)

    @staticmethod
    def _place(link, a: np.ndarray, b: np.ndarray) -> None:
        wxyz, centre, _ = link_pose(a, b)
        link.wxyz, link.position = wxyz, centre

    def show(self, sample: Mapping[str, float]) -> None:
        pose = planar_pose(self.arm, self.scale, sample)
        origin = np.zeros(3)
        if pose.elbow is not None and pose.hand is not None:
            self._place(self.upper, origin, pose.elbow)
            self._place(self.fore, pose.elbow, pose.hand)
            self.elbow.position, self.hand.position = pose.elbow, pose.hand
            self.info.position = pose.hand + np.array([0.04, 0.0, 0.03])
        if pose.ghost_elbow is not None and pose.ghost_hand is not None:
            self._place(self.ghost_upper, origin, pose.ghost_elbow)
            self._place(self.ghost_fore, pose.ghost_elbow, pose.ghost_hand)
            self.ghost_hand.position = pose.ghost_hand
        if pose.target is not None:
            self.target.position = pose.target
            if pose.bound is not None:
                centre = (pose.target[0], pose.target[1] if self.arm.plane == "horizontal" else pose.target[2])
                self.bound.points = rectangle_segments(self.arm, centre, pose.bound)
                self.bound.visible = True
        self.hand.scale = stiffness_size(pose.stiffness_share)
        self.hand.color = stiffness_colour(pose.stiffness_share)
        self.info.text = pose.info
        if pose.mode != self.mode and (pose.mode or self.mode is None):
            self.mode = pose.mode
            colour = MODE_COLOURS.get(pose.mode, MODE_COLOURS[""])
            self.upper.color = self.fore.color = colour
            self.label.text = pose.mode.replace("_", " ") or "waiting"

    def _segments(self, points: np.ndarray) -> np.ndarray:
        segments = polyline_segments(self.arm.to_view(np.asarray(points, float).reshape(-1, 2)))
        return segments if len(segments) else NO_SEGMENTS

    def show_trails(self, reference: Mapping[str, np.ndarray] | None, hand: Mapping[str, np.ndarray]) -> None:
        """The desired hand path from the ``reference`` samples' columns (None: keep the one drawn) and the
        hand's trail from the ``hand`` samples' (``geometry.path_points``)."""
        if reference is not None:
            self.reference_path.points = self._segments(path_points(self.arm, reference, reference=True))
        self.hand_trail.points = self._segments(path_points(self.arm, hand))
