"""Cable arm task: the reference starts where the arm is, is twice differentiable, and follows the ellipse."""

import math

import numpy as np
import pytest

from devices.sim.cable_arm import kinematics as kin
from devices.sim.cable_arm import plant as pl
from devices.sim.cable_arm import task as tk
from devices.sim.cable_arm.anthropometry import Subject

SUBJECT = Subject()
TASK = tk.EllipseTask()
PATH = tk.path_for(TASK, SUBJECT.upper_arm_length, SUBJECT.grip_distance)
ANCHOR = (-0.04, 0.19)


def reference(times):
    return np.array([tk.joint_reference(PATH, ANCHOR, float(t)) for t in times])


def test_reference_starts_at_the_anchor_at_rest_and_holds_it_before():
    for tau in (-1.0, 0.0):
        assert tk.joint_reference(PATH, ANCHOR, tau) == (*ANCHOR, 0.0, 0.0, 0.0, 0.0)
    q = tk.joint_reference(PATH, ANCHOR, 1e-3)
    assert q[:2] == pytest.approx(ANCHOR, abs=1e-8)


def test_reference_is_twice_differentiable_through_the_phase_changes():
    h = 1e-3
    t = np.arange(0.0, TASK.approach_s + TASK.ramp_s + TASK.period_s, h)
    r = reference(t)
    for k in range(2):
        np.testing.assert_allclose(np.gradient(r[:, k], h)[2:-2], r[2:-2, 2 + k], atol=2e-5)
        np.testing.assert_allclose(np.gradient(r[:, 2 + k], h)[2:-2], r[2:-2, 4 + k], atol=2e-4)
    assert np.max(np.abs(np.diff(r[:, 4:], axis=0))) < 2e-3  # no acceleration steps (rad/s² per ms)


def test_after_the_approach_the_handle_is_on_the_ellipse():
    t = np.arange(TASK.approach_s, TASK.approach_s + 2 * TASK.period_s, 0.05)
    for row in reference(t):
        x, y = kin.forward(PATH.l1, PATH.l2, row[0], row[1])
        u, v = (x - TASK.centre_x) / TASK.radius_x, (y - TASK.centre_y) / TASK.radius_y
        assert u * u + v * v == pytest.approx(1.0, abs=1e-9)
    x, y = kin.forward(PATH.l1, PATH.l2, *tk.joint_reference(PATH, ANCHOR, TASK.approach_s)[:2])
    assert (x, y) == pytest.approx((TASK.centre_x, TASK.centre_y - TASK.radius_y), abs=1e-9)


def test_phase_speed_reaches_one_turn_per_period():
    s0 = tk.phase(TASK, TASK.ramp_s + 1.0)[0]
    s1 = tk.phase(TASK, TASK.ramp_s + 1.0 + TASK.period_s)[0]
    assert s1 - s0 == pytest.approx(2 * math.pi)
    assert tk.phase(TASK, 0.0) == (0.0, 0.0, 0.0)


def test_the_default_task_stays_in_the_workspace_and_an_unreachable_one_is_refused():
    params = pl.PlantParams()
    tk.check_reachable(TASK, PATH.l1, PATH.l2, params.joint_min, params.joint_max)
    with pytest.raises(ValueError, match="leaves the workspace"):
        tk.check_reachable(tk.EllipseTask(centre_x=0.7, radius_x=0.2), PATH.l1, PATH.l2,
                           params.joint_min, params.joint_max)
    with pytest.raises(ValueError, match="straightens the elbow"):
        tk.check_reachable(tk.EllipseTask(centre_x=0.45, centre_y=-0.45, radius_x=0.05, radius_y=0.05),
                           PATH.l1, PATH.l2, params.joint_min, params.joint_max)
    with pytest.raises(ValueError, match="period_s"):
        tk.EllipseTask(period_s=0.0)
