"""Two-link planar kinematics and dynamics: IK o FK, M SPD, M' - 2C skew, against the simulator's plant."""

import math

import numpy as np
import pytest

from controllers.stiffness_mapping import ArmModel, forward, inverse, inverse_dynamics, jacobian, joint_reference
from controllers.stiffness_mapping.arm import coriolis_matrix, jacobian_rate, joint_torque, mass_matrix
from devices.sim.end_effector import plant

ARM = ArmModel(endpoint_mass_x=0.46, endpoint_mass_y=0.40)
RNG = np.random.default_rng(3)
POSES = [(RNG.uniform(-0.5, 2.6), RNG.uniform(0.2, 2.9)) for _ in range(200)]


def test_ik_of_fk_round_trip():
    for q1, q2 in POSES:
        x, y = forward(ARM, q1, q2)
        r1, r2 = inverse(ARM, x, y)
        assert (r1, r2) == pytest.approx((q1, q2), abs=1e-9)
        assert forward(ARM, r1, r2) == pytest.approx((x, y), abs=1e-12)


def test_ik_never_returns_nan_and_keeps_j_invertible():
    for x, y in ((1.0, 1.0), (0.0, 0.0), (0.40815, 0.0), (1e-9, 0.0)):
        q1, q2 = inverse(ARM, x, y)
        assert math.isfinite(q1) and math.isfinite(q2)
        j11, j12, j21, j22 = jacobian(ARM, q1, q2)
        assert abs(j11 * j22 - j12 * j21) > 1e-3


def test_jacobian_and_its_rate_by_finite_differences():
    h = 1e-6
    for q1, q2 in POSES[:20]:
        j = np.array(jacobian(ARM, q1, q2)).reshape(2, 2)
        fd = np.column_stack([(np.array(forward(ARM, q1 + h, q2)) - forward(ARM, q1 - h, q2)) / (2 * h),
                              (np.array(forward(ARM, q1, q2 + h)) - forward(ARM, q1, q2 - h)) / (2 * h)])
        np.testing.assert_allclose(j, fd, atol=1e-8)
        w = RNG.normal(size=2)
        jd = (np.array(jacobian(ARM, q1 + h * w[0], q2 + h * w[1])) - jacobian(ARM, q1 - h * w[0], q2 - h * w[1])) / (2 * h)
        np.testing.assert_allclose(jacobian_rate(ARM, q1, q2, *w), jd, atol=1e-8)


def test_mass_matrix_is_spd_and_mdot_minus_2c_is_skew():
    h = 1e-6
    for q1, q2 in POSES:
        m11, m12, m22 = mass_matrix(ARM, q1, q2)
        assert m11 > 0 and m11 * m22 - m12 * m12 > 0
        w = RNG.normal(size=2)
        mp = np.array(mass_matrix(ARM, q1 + h * w[0], q2 + h * w[1]))
        mm = np.array(mass_matrix(ARM, q1 - h * w[0], q2 - h * w[1]))
        d11, d12, d22 = (mp - mm) / (2 * h)
        mdot = np.array([[d11, d12], [d12, d22]])
        c = np.array(coriolis_matrix(ARM, q1, q2, *w)).reshape(2, 2)
        s = mdot - 2 * c
        np.testing.assert_allclose(s, -s.T, atol=1e-7)


def test_dynamics_equal_the_simulators_plant():
    p = plant.ArmParams(endpoint_mass_x=0.46, endpoint_mass_y=0.40)
    for q1, q2 in POSES[:50]:
        assert mass_matrix(ARM, q1, q2) == pytest.approx(plant.mass_matrix(p, q1, q2), rel=1e-12)
        w = tuple(RNG.normal(size=2))
        assert coriolis_matrix(ARM, q1, q2, *w) == pytest.approx(plant.coriolis_matrix(p, q1, q2, *w), rel=1e-9, abs=1e-12)
        # M q'' + C q' = tau + J^T F: the plant's accelerations for tau = inverse dynamics, F = 0, no friction
        qdd = tuple(RNG.normal(size=2))
        tau = inverse_dynamics(ARM, (q1, q2), w, qdd)
        free = plant.ArmParams(endpoint_mass_x=0.46, endpoint_mass_y=0.40, viscous_1=0.0, viscous_2=0.0,
                               q1_min=-10.0, q1_max=10.0, q2_min=-10.0, q2_max=10.0)
        got = plant.accelerations(free, plant.ArmInputs(*tau), q1, q2, *w)
        assert got == pytest.approx(qdd, abs=1e-9)
        f = tuple(RNG.normal(size=2))
        assert joint_torque(ARM, q1, q2, *f) == pytest.approx(
            (np.array(jacobian(ARM, q1, q2)).reshape(2, 2).T @ f), abs=1e-12)


def test_joint_reference_differentiates_the_task_trajectory():
    """Along a circle, q_r' and q_r'' equal finite differences of IK(X(t))."""
    def xt(t):
        return (0.07 * math.cos(t), 0.27 + 0.07 * math.sin(t))

    h = 1e-4
    for t in np.linspace(0, 6, 13):
        x = xt(t)
        xd = (-0.07 * math.sin(t), 0.07 * math.cos(t))
        xdd = (-0.07 * math.cos(t), -0.07 * math.sin(t))
        q, qd, qdd = joint_reference(ARM, x, xd, xdd)
        qp, qm = np.array(inverse(ARM, *xt(t + h))), np.array(inverse(ARM, *xt(t - h)))
        np.testing.assert_allclose(q, inverse(ARM, *x))
        np.testing.assert_allclose(qd, (qp - qm) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(qdd, (qp - 2 * np.array(q) + qm) / h ** 2, atol=1e-5)
