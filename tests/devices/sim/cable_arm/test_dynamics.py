"""Cable arm: kinematics and rigid-body dynamics against independent references (the centres of mass placed
by hand, finite differences) and the structural properties of M and C."""

import math

import numpy as np
import pytest

from devices.sim.cable_arm import dynamics as dy
from devices.sim.cable_arm import kinematics as kin
from devices.sim.cable_arm import plant as pl
from devices.sim.cable_arm import task as tk
from devices.sim.cable_arm.anthropometry import Segment, Subject, combine

ARM = pl.coupled_arm(Subject())
RNG = np.random.default_rng(7)
POSTURES = [(float(a), float(b)) for a, b in zip(RNG.uniform(-0.5, 2.0, 12), RNG.uniform(0.05, 2.4, 12))]


def centres(q1, q2, a=ARM):
    """Centres of mass of the two bodies (m), written from the geometry, not from the module."""
    c1 = np.array([a.lc1 * math.sin(q1), -a.lc1 * math.cos(q1)])
    elbow = np.array([a.l1 * math.sin(q1), -a.l1 * math.cos(q1)])
    c2 = elbow + a.lc2 * np.array([math.sin(q1 + q2), -math.cos(q1 + q2)])
    return c1, c2


def potential(q1, q2, a=ARM):
    c1, c2 = centres(q1, q2, a)
    return a.g0 * (a.m1 * c1[1] + a.m2 * c2[1])


def kinetic(q, qd, a=ARM, h=1e-6):
    """½ Σ m |v_c|² + ½ I ω², the centres' velocities by central differences along q̇."""
    qp, qm = np.add(q, h * np.asarray(qd)), np.subtract(q, h * np.asarray(qd))
    (p1, p2), (m1, m2) = centres(*qp, a), centres(*qm, a)
    v1, v2 = (p1 - m1) / (2 * h), (p2 - m2) / (2 * h)
    return 0.5 * (a.m1 * v1 @ v1 + a.m2 * v2 @ v2 + a.I1 * qd[0] ** 2 + a.I2 * (qd[0] + qd[1]) ** 2)


def matrix(m):
    m11, m12, m22 = m
    return np.array([[m11, m12], [m12, m22]])


@pytest.mark.parametrize("q", POSTURES)
def test_mass_matrix_symmetric_positive_definite_and_the_kinetic_energy(q):
    m = matrix(dy.mass_matrix(ARM, q[1]))
    assert np.all(np.linalg.eigvalsh(m) > 0)
    for qd in RNG.normal(0, 1.5, (3, 2)):
        assert 0.5 * qd @ m @ qd == pytest.approx(kinetic(q, qd), rel=1e-6)


@pytest.mark.parametrize("q", POSTURES)
def test_mdot_minus_2c_is_skew_symmetric(q):
    qd = RNG.normal(0, 2.0, 2)
    h = 1e-6
    m_dot = (matrix(dy.mass_matrix(ARM, q[1] + h * qd[1])) - matrix(dy.mass_matrix(ARM, q[1] - h * qd[1]))) / (2 * h)
    c = np.array(dy.coriolis_matrix(ARM, q[1], *qd)).reshape(2, 2)
    n = m_dot - 2 * c
    np.testing.assert_allclose(n + n.T, 0.0, atol=1e-7)
    assert qd @ n @ qd == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("q", POSTURES)
def test_gravity_is_the_gradient_of_the_potential(q):
    h = 1e-6
    grad = [(potential(q[0] + h, q[1]) - potential(q[0] - h, q[1])) / (2 * h),
            (potential(q[0], q[1] + h) - potential(q[0], q[1] - h)) / (2 * h)]
    np.testing.assert_allclose(dy.gravity(ARM, *q), grad, atol=1e-6)
    assert dy.potential_energy(ARM, *q) == pytest.approx(potential(*q) - potential(0.0, 0.0), abs=1e-9)


def test_forward_dynamics_inverts_inverse_dynamics():
    for q in POSTURES:
        qd, qdd = RNG.normal(0, 1, 2), RNG.normal(0, 3, 2)
        tau = dy.inverse_dynamics(ARM, *q, *qd, *qdd)
        np.testing.assert_allclose(dy.forward_dynamics(ARM, *q, *qd, *tau), qdd, atol=1e-9)


def test_the_plant_fast_path_computes_the_rigid_body_accelerations():
    params = pl.PlantParams()
    for q in POSTURES[:6]:
        if not all(lo < x < hi for x, lo, hi in zip(q, params.joint_min, params.joint_max)):
            continue
        v = tuple(RNG.normal(0, 1, 2))
        th = tuple(RNG.normal(0, 3, 2))
        p = (q[0] + 0.003, q[1] - 0.002)  # cables deflected: τ_c = K Δ while both strands are taut
        a1, a2, *_ = pl._forces(params, *q, *v, *p, *v, 0.0, 0.0, *th)
        tau_c = [d.stiffness * (pi - qi) for d, pi, qi in zip(params.drives, p, q)]
        tau = [tau_c[i] + th[i] - params.joint_damping[i] * v[i] for i in range(2)]
        np.testing.assert_allclose((a1, a2), dy.forward_dynamics(params.arm, *q, *v, *tau), rtol=1e-12, atol=1e-12)


def test_combining_segments_keeps_mass_centre_and_inertia_about_the_joint():
    a, b = Segment(2.0, 0.1, 0.01), Segment(1.0, 0.3, 0.02)
    c = combine(a, b)
    assert c.mass == 3.0
    assert c.com == pytest.approx((2.0 * 0.1 + 1.0 * 0.3) / 3.0)
    about_joint = a.inertia + a.mass * a.com ** 2 + b.inertia + b.mass * b.com ** 2
    assert c.inertia + c.mass * c.com ** 2 == pytest.approx(about_joint)


def test_default_subject_matches_the_anthropometric_table():
    s = Subject()
    assert s.upper_arm_length == pytest.approx(0.186 * 1.85)
    assert s.upper_arm().mass == pytest.approx(0.028 * 83)
    assert s.forearm_hand().mass == pytest.approx(0.022 * 83)
    assert s.forearm_hand().com == pytest.approx(0.682 * 0.146 * 1.85)
    with pytest.raises(ValueError, match="height_m"):
        Subject(height_m=3.0)


# --- kinematics -------------------------------------------------------------------------------------------

L1, L2 = ARM.l1, ARM.l2


@pytest.mark.parametrize("q", POSTURES)
def test_inverse_kinematics_round_trip(q):
    x, y = kin.forward(L1, L2, *q)
    q1, q2 = kin.inverse(L1, L2, x, y)
    assert q2 == pytest.approx(q[1], abs=1e-9)
    assert math.remainder(q1 - q[0], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    # the handle is where the links put it
    ex, ey = kin.elbow(L1, q[0])
    assert math.hypot(x - ex, y - ey) == pytest.approx(L2)


def test_out_of_reach_is_an_error():
    with pytest.raises(ValueError, match="out of reach"):
        kin.inverse(L1, L2, L1 + L2 + 0.01, 0.0)


@pytest.mark.parametrize("q", POSTURES[:6])
def test_jacobian_and_its_derivative_by_finite_differences(q):
    h = 1e-6
    j = np.array(kin.jacobian(L1, L2, *q)).reshape(2, 2)
    for k in range(2):
        dq = np.zeros(2)
        dq[k] = h
        col = (np.array(kin.forward(L1, L2, *(q + dq))) - np.array(kin.forward(L1, L2, *(q - dq)))) / (2 * h)
        np.testing.assert_allclose(j[:, k], col, atol=1e-8)
    qd = RNG.normal(0, 1, 2)
    jp = np.array(kin.jacobian(L1, L2, *(q + h * qd))).reshape(2, 2)
    jm = np.array(kin.jacobian(L1, L2, *(q - h * qd))).reshape(2, 2)
    np.testing.assert_allclose(kin.jacobian_dot_qd(L1, L2, *q, *qd), ((jp - jm) / (2 * h)) @ qd, atol=1e-7)


def test_the_fused_inverse_motion_equals_its_parts():
    for q in POSTURES[:6]:
        if q[1] < 0.2:
            continue
        x, y = kin.forward(L1, L2, *q)
        xd, yd, xdd, ydd = RNG.normal(0, 0.3, 4)
        q1, q2 = kin.inverse(L1, L2, x, y)
        qd = kin.joint_velocity(L1, L2, q1, q2, xd, yd)
        qdd = kin.joint_acceleration(L1, L2, q1, q2, *qd, xdd, ydd)
        np.testing.assert_allclose(tk._inverse_motion(L1, L2, x, y, xd, yd, xdd, ydd), (q1, q2, *qd, *qdd),
                                   atol=1e-9)
