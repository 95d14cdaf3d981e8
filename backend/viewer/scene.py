"""The 3D arm scene of one viewer: healthy-arm ghost, affected forearm, exoskeleton link, elbow joint.

Geometry in metres, the elbow at the origin, the upper arm hanging along +Z above it; the forearm turns
in the x–z plane, θ = 0 hanging down (−Z) and flexion towards +X. The elbow sphere grows and reddens
with the applied stiffness; the exoskeleton link takes the colour of the assistance mode.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from devices.protocol.columns import mode_name

UPPER_ARM_M = 0.30
FOREARM_M = 0.30
MODE_COLOURS = {  # RGB 0–255, the dashboard's mode colours
    "patient_in_charge": (46, 160, 67),
    "cooperation": (230, 160, 20),
    "robot_in_charge": (210, 50, 50),
    "": (120, 120, 120),
}
STIFFNESS_RANGE = (16.95, 119.49)  # N·m/rad, the PVSED's VSA range, for the joint's size and colour


def _about_y(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0])


def forearm_pose(theta: float, length: float = FOREARM_M, offset_y: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(wxyz, position) of a +Z cylinder of ``length`` from the elbow along the forearm at angle ``theta``."""
    direction = np.array([math.sin(theta), 0.0, -math.cos(theta)])
    return _about_y(math.pi - theta), direction * length / 2 + np.array([0.0, offset_y, 0.0])


class ArmScene:
    """Scene nodes of one client (``client.scene``), updated with the latest telemetry sample."""

    def __init__(self, scene: viser.SceneApi, title: str):
        self.scene = scene
        scene.set_up_direction("+z")
        scene.add_cylinder("/arm/upper", radius=0.035, height=UPPER_ARM_M, color=(200, 170, 150),
                           position=(0.0, 0.0, UPPER_ARM_M / 2))
        wxyz, position = forearm_pose(0.0)
        self.ghost = scene.add_cylinder("/arm/healthy_ghost", radius=0.03, height=FOREARM_M, color=(140, 180, 255),
                                        opacity=0.35, wxyz=wxyz, position=position)
        self.forearm = scene.add_cylinder("/arm/affected_forearm", radius=0.03, height=FOREARM_M,
                                          color=(220, 180, 160), wxyz=wxyz, position=position)
        wxyz, position = forearm_pose(0.0, offset_y=-0.05)
        self.link = scene.add_box("/arm/exoskeleton_link", dimensions=(0.02, 0.02, FOREARM_M),
                                  color=MODE_COLOURS[""], wxyz=wxyz, position=position)
        self.joint = scene.add_icosphere("/arm/elbow_joint", radius=0.045, color=(160, 160, 160))
        self.label = scene.add_label("/arm/mode_label", text=title, position=(0.0, 0.0, UPPER_ARM_M + 0.08))
        self.mode = ""

    def update(self, theta_ref: float, theta: float, stiffness: float, mode_code: float) -> None:
        if math.isfinite(theta_ref):
            self.ghost.wxyz, self.ghost.position = forearm_pose(theta_ref)
        if math.isfinite(theta):
            self.forearm.wxyz, self.forearm.position = forearm_pose(theta)
            self.link.wxyz, self.link.position = forearm_pose(theta, offset_y=-0.05)
        if math.isfinite(stiffness):
            low, high = STIFFNESS_RANGE
            share = min(max((stiffness - low) / (high - low), 0.0), 1.0)
            self.joint.scale = 0.7 + 0.9 * share
            self.joint.color = (int(120 + 135 * share), int(160 - 110 * share), int(160 - 110 * share))
        mode = mode_name(mode_code)
        if mode != self.mode:
            self.mode = mode
            self.link.color = MODE_COLOURS.get(mode, MODE_COLOURS[""])
            self.label.text = mode.replace("_", " ") or "waiting"
