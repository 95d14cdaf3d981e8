"""End-effector arm: kinematics and rigid-body dynamics against invariants and independent references."""

import math
from dataclasses import replace

import numpy as np
import pytest

from devices.sim.end_effector import kinematics as kin
from devices.sim.end_effector import plant as pl

L1, L2 = 0.22815, 0.180  # Table 1


def frictionless(**changes) -> pl.ArmParams:
    """No viscous or dry friction, stops out of the way."""
    values = dict(viscous_1=0.0, viscous_2=0.0, static_1=0.0, static_2=0.0, coulomb_1=0.0, coulomb_2=0.0,
                  q1_min=-1e9, q1_max=1e9, q2_min=-1e9, q2_max=1e9, endpoint_mass_x=0.46, endpoint_mass_y=0.40)
    values.update(changes)
    return replace(pl.ArmParams(), **values)


def workspace_samples(n=200, seed=1):
    rng = np.random.default_rng(seed)
    p = pl.ArmParams()
    return [(float(rng.uniform(p.q1_min, p.q1_max)), float(rng.uniform(p.q2_min, p.q2_max))) for _ in range(n)]


def as_matrix(m11, m12, m22):
    return np.array([[m11, m12], [m12, m22]])


def test_table_1_values_and_stated_assumptions():
    p = pl.ArmParams()
    assert (p.L1, p.m1, p.L2, p.m2) == (0.22815, 0.76, 0.180, 0.148)
    assert p.lc1 == pytest.approx(L1 / 2) and p.lc2 == pytest.approx(L2 / 2)
    assert p.I1 == pytest.approx(0.76 * L1**2 / 12) and p.I2 == pytest.approx(0.148 * L2**2 / 12)
    assert p.static_1 > p.coulomb_1 > 0 and p.static_2 > p.coulomb_2 > 0


def test_forward_inverse_round_trip_over_the_workspace():
    for q1, q2 in workspace_samples():
        x, y = kin.forward(L1, L2, q1, q2)
        r1, r2 = kin.inverse(L1, L2, x, y)
        assert (r1, r2) == pytest.approx((q1, q2), abs=1e-9)
        assert kin.forward(L1, L2, r1, r2) == pytest.approx((x, y), abs=1e-12)


def test_jacobian_is_the_derivative_of_forward_kinematics():
    eps = 1e-6
    for q1, q2 in workspace_samples(50):
        j = np.array(kin.jacobian(L1, L2, q1, q2)).reshape(2, 2)
        fd = np.column_stack([
            (np.array(kin.forward(L1, L2, q1 + eps, q2)) - kin.forward(L1, L2, q1 - eps, q2)) / (2 * eps),
            (np.array(kin.forward(L1, L2, q1, q2 + eps)) - kin.forward(L1, L2, q1, q2 - eps)) / (2 * eps)])
        np.testing.assert_allclose(j, fd, atol=1e-8)
        w = (0.3, -0.7)
        v = kin.handle_velocity(L1, L2, q1, q2, *w)
        assert kin.joint_velocity(L1, L2, q1, q2, *v) == pytest.approx(w, abs=1e-9)


def test_mass_matrix_is_symmetric_positive_definite_over_the_workspace():
    p = pl.ArmParams()
    for q1, q2 in workspace_samples():
        m = as_matrix(*pl.mass_matrix(p, q1, q2))
        assert np.all(np.linalg.eigvalsh(m) > 1e-4)


def test_kinetic_energy_equals_the_sum_over_the_bodies():
    """½ q̇ᵀ M q̇ against the links' centre-of-mass velocities and rotations and the endpoint mass."""
    p = pl.ArmParams(endpoint_mass_x=0.46, endpoint_mass_y=0.40)
    rng = np.random.default_rng(2)
    for q1, q2 in workspace_samples(50):
        w1, w2 = rng.normal(size=2)
        v_c1 = p.lc1 * w1  # speed of link 1's centre of mass
        c2x = -L1 * math.sin(q1) * w1 - p.lc2 * math.sin(q1 + q2) * (w1 + w2)
        c2y = L1 * math.cos(q1) * w1 + p.lc2 * math.cos(q1 + q2) * (w1 + w2)
        ex, ey = kin.handle_velocity(L1, L2, q1, q2, w1, w2)
        bodies = (0.5 * p.m1 * v_c1**2 + 0.5 * p.I1 * w1**2 + 0.5 * p.m2 * (c2x**2 + c2y**2)
                  + 0.5 * p.I2 * (w1 + w2) ** 2 + 0.5 * (0.46 * ex**2 + 0.40 * ey**2))
        assert pl.kinetic_energy(p, pl.ArmState(q1, q2, w1, w2)) == pytest.approx(bodies, rel=1e-12)


def test_isotropic_endpoint_mass_is_a_heavier_forearm_link():
    """A point mass m at the tip is link 2 with mass m2 + m, its centre of mass and inertia moved."""
    m = 0.3
    p = pl.ArmParams(endpoint_mass_x=m, endpoint_mass_y=m)
    m2 = p.m2 + m
    lc2 = (p.m2 * p.lc2 + m * L2) / m2
    i2 = p.I2 + p.m2 * (p.lc2 - lc2) ** 2 + m * (L2 - lc2) ** 2
    merged = pl.ArmParams(m2=m2, lc2=lc2, I2=i2, endpoint_mass_x=0.0, endpoint_mass_y=0.0)
    for q1, q2 in workspace_samples(30):
        np.testing.assert_allclose(pl.mass_matrix(p, q1, q2), pl.mass_matrix(merged, q1, q2), rtol=1e-12)
        np.testing.assert_allclose(pl.coriolis_matrix(p, q1, q2, 0.4, -1.1),
                                   pl.coriolis_matrix(merged, q1, q2, 0.4, -1.1), rtol=1e-9, atol=1e-12)


def dM_dq(p, q1, q2, eps=1e-6):
    d1 = (as_matrix(*pl.mass_matrix(p, q1 + eps, q2)) - as_matrix(*pl.mass_matrix(p, q1 - eps, q2))) / (2 * eps)
    d2 = (as_matrix(*pl.mass_matrix(p, q1, q2 + eps)) - as_matrix(*pl.mass_matrix(p, q1, q2 - eps))) / (2 * eps)
    return d1, d2


def test_mdot_minus_2c_is_skew_symmetric():
    p = pl.ArmParams(endpoint_mass_x=0.46, endpoint_mass_y=0.40)
    rng = np.random.default_rng(3)
    for q1, q2 in workspace_samples(50):
        w = rng.normal(size=2)
        d1, d2 = dM_dq(p, q1, q2)
        m_dot = d1 * w[0] + d2 * w[1]
        n = m_dot - 2.0 * np.array(pl.coriolis_matrix(p, q1, q2, *w)).reshape(2, 2)
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-8)


def test_coriolis_vector_equals_the_christoffel_symbols_of_m():
    """C(q, q̇) q̇ against Σ_ij Γ_kij q̇_i q̇_j with Γ from finite differences of M (the Lagrangian reference)."""
    p = pl.ArmParams(endpoint_mass_x=0.46, endpoint_mass_y=0.40)
    rng = np.random.default_rng(4)
    for q1, q2 in workspace_samples(30):
        w = rng.normal(size=2)
        dm = dM_dq(p, q1, q2)  # dm[i][k, j] = ∂M_kj/∂q_i
        ref = np.zeros(2)
        for k in range(2):
            for i in range(2):
                for j in range(2):
                    ref[k] += 0.5 * (dm[i][k, j] + dm[j][k, i] - dm[k][i, j]) * w[i] * w[j]
        c = np.array(pl.coriolis_matrix(p, q1, q2, *w)).reshape(2, 2)
        np.testing.assert_allclose(c @ w, ref, atol=1e-8)


def test_smooth_step_equals_the_reference_midpoint():
    """The written-out integrator is the textbook midpoint rule over ``accelerations``, also in the stops."""
    p = pl.ArmParams(endpoint_mass_x=0.46, endpoint_mass_y=0.40)
    rng = np.random.default_rng(5)
    in_stops = 0
    state = pl.ArmState(math.radians(140.0), math.radians(150.0), 0.0, 0.0)
    for _ in range(3000):
        inputs = pl.ArmInputs(*rng.uniform(-12, 12, 2), *rng.uniform(-30, 30, 2))
        fast = pl.smooth_step(p, state, inputs, 1e-3)
        slow = pl.reference_smooth_step(p, state, inputs, 1e-3)
        np.testing.assert_allclose(fast, slow, rtol=1e-11, atol=1e-12)
        in_stops += not (p.q1_min <= slow.q1 <= p.q1_max and p.q2_min <= slow.q2 <= p.q2_max)
        state = slow
    assert in_stops > 100


def free_motion_drift(dt, seconds=2.0):
    p = frictionless()
    state = pl.ArmState(0.5, 1.5, 2.0, -3.0)
    e0 = pl.energy(p, state)
    for _ in range(int(round(seconds / dt))):
        state = pl.advance(p, state, pl.ArmInputs(), dt)
    return abs(pl.energy(p, state) - e0) / e0


def test_energy_is_conserved_without_damping_friction_or_actuation():
    """Free motion at 2–3 rad/s (ten times the task's speeds): energy held to the integrator's tolerance,
    and the error falls with dt² (a second-order method)."""
    coarse, fine = free_motion_drift(1e-3), free_motion_drift(0.5e-3)
    assert coarse < 1e-5
    assert 3.0 < coarse / fine < 5.0


def test_energy_is_conserved_in_the_stops():
    p = frictionless(q2_min=math.radians(10.0), q2_max=math.radians(160.0), stop_damping=0.0)
    state = pl.ArmState(0.5, math.radians(150.0), 0.0, 4.0)  # runs into the elbow's upper stop and back
    e0 = pl.energy(p, state)
    hit = False
    for _ in range(1000):
        state = pl.advance(p, state, pl.ArmInputs(), 1e-4)
        hit |= state.q2 > p.q2_max
    assert hit
    assert pl.energy(p, state) == pytest.approx(e0, rel=1e-4)


def test_viscous_friction_only_dissipates():
    p = frictionless(viscous_1=0.1, viscous_2=0.025)
    state = pl.ArmState(0.5, 1.5, 2.0, -3.0)
    energies = []
    for _ in range(2000):
        state = pl.advance(p, state, pl.ArmInputs(), 1e-3)
        energies.append(pl.energy(p, state))
    assert np.all(np.diff(energies) < 0)


def test_stops_push_back_and_never_pull():
    p = pl.ArmParams()
    assert pl.stop_torque(300, 3, 0.0, 1.0, 1.01, 0.0) < 0
    assert pl.stop_torque(300, 3, 0.0, 1.0, -0.01, 0.0) > 0
    assert pl.stop_torque(300, 3, 0.0, 1.0, 1.001, -5.0) == 0.0  # leaving fast: damping would pull
    state = pl.ArmState(1.0, p.q2_max - 0.01, 0.0, 0.0)
    for _ in range(2000):  # the elbow driven into its stop at full cylinder torque
        state = pl.advance(p, state, pl.ArmInputs(0.0, 4.8), 1e-3)
    assert 0.0 < state.q2 - p.q2_max < 4.8 / p.stop_stiffness * 1.05


def test_circle_task_is_continuous_and_its_derivatives_are_consistent():
    from devices.sim.end_effector.task import CircleTask, circle, circle_array

    task = CircleTask()
    t = np.arange(0.0, task.steady_from + task.period_s, 1e-3)
    scalar = np.array([circle(task, ti) for ti in t])
    np.testing.assert_allclose(scalar, circle_array(task, t), atol=1e-12)
    np.testing.assert_allclose(np.hypot(scalar[:, 0] - task.center_x, scalar[:, 1] - task.center_y), task.radius)
    # velocity and acceleration are the time derivatives (central differences), also across the ramp
    np.testing.assert_allclose(np.gradient(scalar[:, 0], t)[1:-1], scalar[1:-1, 2], atol=1e-6)
    np.testing.assert_allclose(np.gradient(scalar[:, 3], t)[1:-1], scalar[1:-1, 5], atol=5e-5)  # jerk steps at the joins
    assert np.abs(np.diff(scalar[:, 4:], axis=0)).max() < 1e-3  # no acceleration step at rest → ramp → circle
    speed = np.hypot(scalar[:, 2], scalar[:, 3])
    assert speed[t > task.steady_from].mean() == pytest.approx(2 * math.pi * task.radius / task.period_s)
