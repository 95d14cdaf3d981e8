"""Bound and error transformation (PPC eq. 3-5, 22): inverse, derivatives against finite differences, guard."""

import math

import numpy as np
import pytest

from controllers.prescribed_performance import bound, flexible_rho_inf, inverse, transform


def test_bound_decays_from_rho_0_to_rho_inf_and_its_rates_are_its_derivatives():
    rho_0, rho_inf, k = 2.0, 0.1, 1.0
    assert bound(rho_0, rho_inf, k, 0.0)[0] == pytest.approx(rho_0)
    assert bound(rho_0, rho_inf, k, 50.0)[0] == pytest.approx(rho_inf)
    h = 1e-5
    for t in (0.0, 0.5, 3.0):
        for rate in (0.0, 0.05):  # rho_inf moving linearly
            r = lambda s: bound(rho_0, rho_inf + rate * s, k, s, rate)
            rho, rho_d, rho_dd = r(t)
            assert rho_d == pytest.approx((r(t + h)[0] - r(t - h)[0]) / (2 * h), rel=1e-6, abs=1e-9)
            assert rho_dd == pytest.approx((r(t + h)[1] - r(t - h)[1]) / (2 * h), rel=1e-5, abs=1e-7)


def test_flexible_bound_widens_with_the_strength_index():
    assert flexible_rho_inf(0.1, 0.7, 0.0) == 0.1
    assert flexible_rho_inf(0.1, 0.7, 1.0) == pytest.approx(0.7)
    assert flexible_rho_inf(0.1, 0.7, 0.5) == pytest.approx(0.4)
    assert flexible_rho_inf(0.1, 0.7, 3.0) == pytest.approx(0.7)  # phi clipped to [0, 1]


@pytest.mark.parametrize("xi", [0.1, 0.7, 2.0])
def test_transform_and_inverse(xi):
    es = np.linspace(-0.97 * xi, 0.97 * xi, 41)
    zs = [transform(float(e), 0.0, xi, 0.0).z for e in es]
    assert np.all(np.diff(zs) > 0)  # monotone
    assert transform(0.0, 0.0, xi, 0.0).z == 0.0
    for e, z in zip(es, zs):
        assert inverse(z, xi) == pytest.approx(e, abs=1e-12)
        # the paper's transformation function: e / xi = tanh z, i.e. z = 1/2 ln((xi + e)/(xi - e))
        assert z == pytest.approx(0.5 * math.log((xi + e) / (xi - e)), rel=1e-12, abs=1e-15)
    assert abs(inverse(5.0, xi)) < xi and abs(inverse(50.0, xi)) <= xi


def test_z_dot_psi_and_omega_against_finite_differences():
    """z(t) = atanh(e(t)/xi(t)) differentiated numerically equals e_dot/psi + omega (eq. 4), with the bound
    shrinking (xi_dot < 0) and the error moving; psi_dot and the rate of omega_psi likewise."""
    rho_0, rho_inf, k = 2.0, 0.1, 1.0

    def e_of(t):
        return 0.08 * math.sin(3.0 * t) + 0.02, 0.24 * math.cos(3.0 * t), -0.72 * math.sin(3.0 * t)

    def at(t):
        rho, rho_d, rho_dd = bound(rho_0, rho_inf, k, t)
        e, ed, _ = e_of(t)
        return transform(e, ed, rho, rho_d, rho_dd)

    h = 1e-6
    for t in (0.2, 1.0, 2.5, 4.0, 8.0):
        tr = at(t)
        assert not tr.clipped
        assert tr.z_dot == pytest.approx((at(t + h).z - at(t - h).z) / (2 * h), rel=1e-5)
        assert tr.psi_dot == pytest.approx((at(t + h).psi - at(t - h).psi) / (2 * h), rel=1e-5, abs=1e-9)
        assert tr.omega_psi == pytest.approx(tr.psi * tr.omega, rel=1e-12, abs=1e-15)
        assert tr.omega_psi_dot == pytest.approx((at(t + h).omega_psi - at(t - h).omega_psi) / (2 * h),
                                                 rel=1e-5, abs=1e-9)
        # eq. 5: e_dot = psi z_dot - omega_psi
        assert e_of(t)[1] == pytest.approx(tr.psi * tr.z_dot - tr.omega_psi, rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("xi_dot", [0.0, -1.0, 1.0])
def test_guard_no_nan_when_the_error_reaches_or_crosses_the_bound(xi_dot):
    xi, margin = 0.1, 0.02
    for e in np.concatenate([np.linspace(-3 * xi, 3 * xi, 601), [xi, -xi, xi * (1 - margin), np.nextafter(xi, 0)]]):
        for e_dot in (-5.0, 0.0, 5.0):
            tr = transform(float(e), e_dot, xi, xi_dot, 10.0, margin)
            values = [tr.e, tr.z, tr.z_dot, tr.psi, tr.psi_dot, tr.omega, tr.omega_psi, tr.omega_psi_dot]
            assert all(math.isfinite(v) for v in values)
            assert tr.psi > 0
            assert tr.clipped == (abs(e) >= (1 - margin) * xi)
            assert abs(tr.e) <= (1 - margin) * xi + 1e-15
            if tr.clipped:
                assert math.copysign(1.0, tr.z) == math.copysign(1.0, e)
                assert abs(tr.z) == pytest.approx(math.atanh(1 - margin))


def test_transform_refuses_a_non_positive_bound():
    with pytest.raises(ValueError):
        transform(0.0, 0.0, 0.0, 0.0)
