"""The 3D view's geometry (backend.viewer.geometry): the 2-DOF arms from telemetry samples, checked against
forward kinematics computed another way (complex numbers), the devices' own kinematics, the simulators'
physical handle and the positions the laws recorded."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from backend.viewer.geometry import (
    MODE_COLOURS,
    PlanarArm,
    StiffnessRange,
    link_pose,
    path_points,
    planar_pose,
    planar_setup,
    polyline_segments,
    rectangle_segments,
    stiffness_colour,
    stiffness_size,
)
from devices.sim.cable_arm import kinematics as cable_kinematics
from devices.sim.end_effector import kinematics as end_effector_kinematics

L1, L2 = 0.22815, 0.180  # the end-effector robot (mapping paper Table 1; devices/sim/end_effector)
l1, l2 = 0.3441, 0.35002  # the cable arm's default subject on the robot (devices/sim/cable_arm)
ANGLES = [(0.0, 0.0), (math.pi / 2, math.pi / 2), (math.pi / 3, math.pi / 2), (0.62, 1.71), (-0.3, 2.4), (1.1, 0.05)]


def complex_horizontal(q1: float, q2: float) -> tuple[complex, complex]:
    """Elbow and hand as complex numbers x + iy: links turned counter-clockwise from x."""
    elbow = L1 * cmath.exp(1j * q1)
    return elbow, elbow + L2 * cmath.exp(1j * (q1 + q2))


def complex_sagittal(q1: float, q2: float) -> tuple[complex, complex]:
    """Elbow and hand, x forward + i·up: a link hanging down (−i) turned forward by its flexion."""
    elbow = -1j * l1 * cmath.exp(1j * q1)
    return elbow, elbow - 1j * l2 * cmath.exp(1j * (q1 + q2))


def rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = wxyz
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


@pytest.mark.parametrize("q", ANGLES)
def test_the_end_effector_arm_lies_on_the_table_as_its_kinematics_say(q):
    arm = PlanarArm("horizontal", L1, L2)
    shoulder, elbow, hand = arm.joints(*q)
    e, h = complex_horizontal(*q)
    assert shoulder == pytest.approx([0, 0, 0])
    assert elbow == pytest.approx([e.real, e.imag, 0.0], abs=1e-12)
    assert hand == pytest.approx([h.real, h.imag, 0.0], abs=1e-12)
    assert hand[:2] == pytest.approx(end_effector_kinematics.forward(L1, L2, *q), abs=1e-12)
    assert np.linalg.norm(elbow) == pytest.approx(L1) and np.linalg.norm(hand - elbow) == pytest.approx(L2)


@pytest.mark.parametrize("q", ANGLES)
def test_the_cable_arm_stands_in_the_sagittal_plane_as_its_kinematics_say(q):
    arm = PlanarArm("sagittal", l1, l2)
    _, elbow, hand = arm.joints(*q)
    e, h = complex_sagittal(*q)
    assert elbow == pytest.approx([e.real, 0.0, e.imag], abs=1e-12)  # forward is x, up is z in the view
    assert hand == pytest.approx([h.real, 0.0, h.imag], abs=1e-12)
    assert (hand[0], hand[2]) == pytest.approx(cable_kinematics.forward(l1, l2, *q), abs=1e-12)
    assert (elbow[0], elbow[2]) == pytest.approx(cable_kinematics.elbow(l1, q[0]), abs=1e-12)


def test_hand_numbers_worked_out_by_hand():
    # end effector, q = (90°, 90°): upper link along +y, forearm pointing back along −x
    _, elbow, hand = PlanarArm("horizontal", L1, L2).joints(math.pi / 2, math.pi / 2)
    assert elbow == pytest.approx([0.0, 0.22815, 0.0], abs=1e-12)
    assert hand == pytest.approx([-0.180, 0.22815, 0.0], abs=1e-12)
    # cable arm hanging straight: the hand l1 + l2 below the shoulder; arm raised forward horizontal
    arm = PlanarArm("sagittal", l1, l2)
    assert arm.joints(0.0, 0.0)[2] == pytest.approx([0.0, 0.0, -0.69412], abs=1e-12)
    assert arm.joints(math.pi / 2, 0.0)[2] == pytest.approx([0.69412, 0.0, 0.0], abs=1e-12)
    # shoulder 30°, elbow 90°: elbow (l1/2, −l1·√3/2), forearm turned to 120° from hanging: (l2·√3/2, l2/2)
    assert arm.joints(math.pi / 6, math.pi / 2)[2] == pytest.approx(
        [0.17205 + 0.30312621, 0.0, -0.29799934 + 0.17501], abs=1e-7)


@pytest.mark.parametrize("controller", ["stiffness_mapping", "prescribed_performance"])
def test_the_view_draws_the_hand_where_the_law_recorded_it_and_the_simulator_had_it(controller):
    """A short offline run on the law's own simulator: the hand drawn from the measured joint angles with the
    device's link lengths is the handle position the law recorded (x, y), and the simulator's physical handle
    to within the encoders' resolution; the desired hand drawn from the reference angles is x_ref, y_ref."""
    from controllers.simulate import run

    record = run(controller, seconds=1.0)
    arm, _ = planar_setup(controller, {}, record.info.model)
    s = record.series
    for i in range(0, len(record.t), 37):
        sample = {name: float(values[i]) for name, values in s.items()}
        pose = planar_pose(arm, StiffnessRange((0.0,), (1.0,), ""), sample)
        hand = (pose.hand[0], pose.hand[1] if arm.plane == "horizontal" else pose.hand[2])
        ghost = (pose.ghost_hand[0], pose.ghost_hand[1] if arm.plane == "horizontal" else pose.ghost_hand[2])
        assert hand == pytest.approx((sample["x"], sample["y"]), abs=1e-9)
        assert ghost == pytest.approx((sample["x_ref"], sample["y_ref"]), abs=1e-9)
        assert hand == pytest.approx((record.truth["handle_x"][i], record.truth["handle_y"][i]), abs=2e-3)
    # the paths: recorded positions, or the forward kinematics of the angles when a recording has none
    with_xy = path_points(arm, s)
    from_q = path_points(arm, {k: v for k, v in s.items() if k not in ("x", "y")})
    assert with_xy == pytest.approx(from_q, abs=1e-9)


def test_link_lengths_follow_the_session_then_the_device_then_the_law():
    arm, scale = planar_setup("stiffness_mapping", {}, None)
    assert (arm.plane, arm.l1, arm.l2) == ("horizontal", L1, L2)
    assert (scale.low, scale.high, scale.unit) == ((20.0, 20.0), (1000.0, 1000.0), "N/m")  # K_d_floor … k_max
    arm, _ = planar_setup("stiffness_mapping", {"L2": 0.2}, {"L1": 0.25, "L2": 0.19})
    assert (arm.l1, arm.l2) == (0.25, 0.2)
    arm, scale = planar_setup("prescribed_performance", {"K_d": [40.0, 12.0], "K_a_max": 100.0}, {"l1": 0.3, "l2": "?"})
    assert (arm.plane, arm.l1, arm.l2) == ("sagittal", 0.3, l2)
    assert (scale.low, scale.high, scale.unit) == ((40.0, 12.0), (140.0, 112.0), "N·m")  # K_d … K_d + K_a_max
    arm, _ = planar_setup("prescribed_performance", {}, {"l1": -1.0, "l2": 0.4})  # refused by the law: its own
    assert (arm.l1, arm.l2) == (l1, l2)


def test_one_pose_from_a_prescribed_performance_sample():
    arm = PlanarArm("sagittal", l1, l2)
    scale = StiffnessRange((35.0, 10.0), (535.0, 510.0), "N·m")
    sample = {"q_0": 0.3, "q_1": 1.4, "q_ref_0": 0.32, "q_ref_1": 1.38, "x": 0.41, "y": -0.2, "x_ref": 0.42,
              "y_ref": -0.19, "stiffness_0": 285.0, "stiffness_1": 10.0, "bound_0": 0.013, "bound_1": 0.013,
              "jsi_0": 0.21, "mode": 1.0}
    pose = planar_pose(arm, scale, sample)
    assert pose.target == pytest.approx([0.42, 0.0, -0.19])
    assert pose.bound == (0.013, 0.013)
    assert pose.stiffness_share == pytest.approx((0.5 + 0.0) / 2)
    assert pose.mode == "cooperation"
    assert pose.info == "stiffness 285 · 10 N·m\nφ 0.21\nbound ±13 mm"
    box = rectangle_segments(arm, (0.42, -0.19), pose.bound)
    corners = box[:, 0, :]
    assert corners[:, 1] == pytest.approx([0, 0, 0, 0])  # in the arm's plane
    assert sorted({round(c, 6) for c in corners[:, 0]}) == [0.407, 0.433]
    assert sorted({round(c, 6) for c in corners[:, 2]}) == [-0.203, -0.177]
    assert np.allclose(box[:, 1], np.roll(box[:, 0], -1, axis=0))  # closed


def test_a_sample_without_angles_leaves_the_arm_as_drawn():
    pose = planar_pose(PlanarArm("horizontal", L1, L2), StiffnessRange((20.0,) * 2, (1000.0,) * 2, "N/m"),
                       {"q_0": math.nan, "q_1": 1.0, "mode": math.nan})
    assert pose.hand is None and pose.ghost_hand is None and pose.target is None and pose.bound is None
    assert math.isnan(pose.stiffness_share) and pose.mode == "" and pose.info == ""
    assert stiffness_colour(pose.stiffness_share) == stiffness_colour(0.0) and stiffness_size(math.nan) == 0.7


def test_the_3d_views_mode_colours_are_the_dashboards():
    import re
    from pathlib import Path

    modes_ts = (Path(__file__).resolve().parents[3] / "frontend" / "src" / "modes.ts").read_text()
    dashboard = {key: tuple(int(hex_[i:i + 2], 16) for i in (0, 2, 4))
                 for key, hex_ in re.findall(r'key: "(\w+)".*?color: "#([0-9a-f]{6})"', modes_ts)}
    dashboard[""] = dashboard.pop("unknown")
    assert dashboard == MODE_COLOURS


@pytest.mark.parametrize("b", [(0.3, 0.1, 0.0), (0.0, 0.0, 0.5), (0.0, 0.0, -0.5), (-0.2, 0.3, -0.1), (0, 1e-9, -1)])
def test_a_link_cylinder_runs_from_one_joint_to_the_next(b):
    a = np.array([0.05, -0.02, 0.1])
    b = a + np.array(b)
    wxyz, centre, length = link_pose(a, b)
    assert np.linalg.norm(wxyz) == pytest.approx(1.0)
    assert length == pytest.approx(np.linalg.norm(b - a))
    assert centre == pytest.approx((a + b) / 2)
    assert rotate(wxyz, np.array([0.0, 0.0, 1.0])) * length == pytest.approx(b - a, abs=1e-6)


def test_polylines_skip_gaps():
    points = np.array([[0, 0, 0], [1, 0, 0], [np.nan, 0, 0], [2, 0, 0], [3, 0, 0]], float)
    segments = polyline_segments(points)
    assert segments.shape == (2, 2, 3)
    assert segments[:, :, 0].tolist() == [[0, 1], [2, 3]]
    assert polyline_segments(np.zeros((1, 3))).shape == (0, 2, 3)
