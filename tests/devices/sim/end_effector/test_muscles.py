"""The paper's EMG → force / stiffness model and the healthy arm's activities (SCIENCE.md §4)."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from devices.sim.end_effector import muscles
from devices.sim.end_effector.task import CircleTask, circle_array

# the paper's identified values, written out here on purpose (not taken from the module under test)
T_F = np.array([[0.306, 0.152, -0.185, 0.651], [0.876, -0.319, 0.583, -0.582]])
T_C = np.array([[293.8, 494.4, -217.8, -390.1], [327.2, 583.5, -353.1, -496.3]])
K0 = np.array([194.1, 178.3])


def paper_stiffness(p):
    n_f = np.eye(4) - T_F.T @ np.linalg.inv(T_F @ T_F.T) @ T_F
    return K0 + (np.asarray(p) @ n_f.T) @ T_C.T


def test_null_space_projector_is_a_projector_onto_the_kernel_of_t_f():
    n_f = muscles.null_space_projector()
    np.testing.assert_allclose(T_F @ n_f, 0.0, atol=1e-12)
    np.testing.assert_allclose(n_f @ n_f, n_f, atol=1e-12)
    np.testing.assert_allclose(n_f, n_f.T, atol=1e-12)
    assert np.linalg.matrix_rank(n_f) == 2
    # the diagonal the paper prints legibly (its off-diagonal signs were lost)
    np.testing.assert_allclose(np.diag(n_f), [0.1088, 0.9165, 0.7669, 0.2078], atol=5e-5)


def test_box_least_squares_matches_a_bounded_solver():
    rng = np.random.default_rng(11)
    for _ in range(30):
        a = rng.normal(size=(4, 4))
        b = rng.normal(scale=2.0, size=(4, 3))
        got = muscles.box_least_squares(a, b)
        for j in range(3):
            ref = lsq_linear(a, b[:, j], bounds=(0.0, 1.0), tol=1e-12)
            assert np.sum((a @ got[:, j] - b[:, j]) ** 2) <= 2.0 * ref.cost + 1e-10


def test_healthy_activities_reproduce_the_paper_stiffness_during_the_circle():
    """The healthy arm's synthesised activities, put through the paper's model (computed here), give an
    endpoint stiffness with x > y near 550 / 450 N/m — as near as P ∈ [0, 1] allows: the closest point
    of the model's reachable set, found here by an independent bounded solver."""
    task = CircleTask()
    healthy = muscles.HealthyActivity(task)
    t = task.steady_from + np.arange(0.0, 2 * task.period_s, 0.01)
    p = healthy.at(t)
    assert p.min() >= 0.0 and p.max() <= 1.0
    k = paper_stiffness(p)
    mean = k.mean(axis=0)
    n_f = np.eye(4) - T_F.T @ np.linalg.inv(T_F @ T_F.T) @ T_F
    closest = lsq_linear(T_C @ n_f, np.array([550.0, 450.0]) - K0, bounds=(0.0, 1.0), tol=1e-12).x
    np.testing.assert_allclose(mean, paper_stiffness(closest), rtol=0.01)
    assert mean[0] > mean[1]
    assert mean == pytest.approx([550.0, 450.0], rel=0.08)
    assert np.ptp(k, axis=0).max() < 0.03 * mean.min()  # "fluctuating at a constant level"
    assert healthy.mean_stiffness == pytest.approx(tuple(mean), rel=1e-3)


def test_healthy_activities_follow_the_force_the_circle_needs():
    """F_end = T_F P tracks F_hold + B_task·Ẋ round the circle (the muscles modulate with the phase)."""
    task = CircleTask()
    model = muscles.ActivityModel()
    healthy = muscles.HealthyActivity(task, model)
    t = task.steady_from + np.arange(0.0, task.period_s, 0.01)
    force = healthy.at(t) @ T_F.T
    needed = model.holding_force + model.task_damping * circle_array(task, t)[:, 2:4]
    assert np.abs(force - needed).max() < 0.2
    assert np.corrcoef(force[:, 0], needed[:, 0])[0, 1] > 0.9
    assert np.ptp(healthy.at(t), axis=0)[0] > 0.2  # the biceps' activity swings with the phase


def test_healthy_activities_are_continuous_from_rest_into_the_periodic_circle():
    task = CircleTask()
    healthy = muscles.HealthyActivity(task)
    t = np.arange(0.0, task.steady_from + 3 * task.period_s, 0.001)
    p = healthy.at(t)
    assert np.abs(np.diff(p, axis=0)).max() < 0.01
    np.testing.assert_allclose(healthy.at(t + task.period_s)[t > task.steady_from],
                               p[t > task.steady_from], atol=1e-9)


def test_scaled_activities_give_proportionally_less_active_stiffness():
    """The affected arm's activities s·P_h: K_enda − K_0 = s·(K_endh − K_0), so K_d = (1 − s)(K_endh − K_0)."""
    healthy = muscles.HealthyActivity(CircleTask())
    p = healthy.at(np.array([10.0, 11.0, 12.5]))
    for s in (0.0, 0.3, 0.8):
        np.testing.assert_allclose(paper_stiffness(s * p) - K0, s * (paper_stiffness(p) - K0), rtol=1e-12)
