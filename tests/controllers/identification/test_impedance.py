"""fit_endpoint_impedance (eq. 18) on perturbation data from a mass-spring-damper integrated by solve_ivp
with Table 2's values, plus sensor noise."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.identification import fit_endpoint_impedance
from controllers.identification.paper import PAPER_B_0, PAPER_K_0, PAPER_M_0

FS = 1000.0  # Hz, sampling of the record
DURATION = 4.0  # s
X0 = np.array([0.35, 0.10])  # m, rest position of the handle
SIGMA_F = 0.05  # N, force-sensor noise
SIGMA_X = 2e-6  # m, encoder noise


def _perturbation(seed):
    """Multisine force 0.5-20 Hz (covers the natural frequencies ~4.8 and ~5.5 Hz), ~3 N peak per axis."""
    rng = np.random.default_rng(seed)
    freqs = np.arange(0.5, 20.01, 0.5)
    amps = rng.uniform(0.05, 0.15, size=(2, freqs.size))
    phases = rng.uniform(0, 2 * np.pi, size=(2, freqs.size))

    def force(t):
        return np.sum(amps * np.sin(2 * np.pi * freqs * t + phases), axis=-1)

    return force


def _simulate(seed):
    """Integrate M x'' + B x' + K (x - x0) = F(t) per axis from rest at x0; F is the force on the arm,
    which the fit's F_H must equal in this sign convention."""
    force = _perturbation(seed)

    def rhs(t, s):
        x, v = s[:2], s[2:]
        return np.concatenate((v, (force(t) - PAPER_B_0 * v - PAPER_K_0 * (x - X0)) / PAPER_M_0))

    t = np.arange(0.0, DURATION, 1.0 / FS)
    sol = solve_ivp(rhs, (0.0, t[-1]), np.concatenate((X0, [0.0, 0.0])), t_eval=t, rtol=1e-10, atol=1e-12, method="DOP853")
    assert sol.success
    x, v = sol.y[:2].T, sol.y[2:].T
    F = np.array([force(ti) for ti in t])
    return t, x, v, F


def _measured(seed):
    """What a device records: noisy position and force; velocity and acceleration by differentiating
    the (noise-free) solver velocity with central differences, independent of the model equation."""
    rng = np.random.default_rng(seed + 1000)
    t, x, v, F = _simulate(seed)
    a = np.gradient(v, t, axis=0, edge_order=2)
    x_meas = x + rng.normal(0.0, SIGMA_X, size=x.shape)
    F_meas = F + rng.normal(0.0, SIGMA_F, size=F.shape)
    # drop the edges where one-sided differences are least accurate
    sl = slice(5, -5)
    return x_meas[sl], v[sl], a[sl], F_meas[sl]


def test_recovers_table2_with_known_rest_position():
    x, v, a, F = _measured(1)
    assert 0.001 < np.max(np.abs(x - X0)) < 0.05  # a small perturbation: 1-50 mm
    fit = fit_endpoint_impedance(x, v, a, F, x0=X0)
    M, B, K = fit
    np.testing.assert_allclose(M, PAPER_M_0, rtol=0.02)
    np.testing.assert_allclose(B, PAPER_B_0, rtol=0.02)
    np.testing.assert_allclose(K, PAPER_K_0, rtol=0.02)
    np.testing.assert_array_equal(fit.x0, X0)
    np.testing.assert_allclose(fit.residual, SIGMA_F, rtol=0.2)


def test_recovers_table2_and_rest_position_when_x0_unknown():
    x, v, a, F = _measured(2)
    fit = fit_endpoint_impedance(x, v, a, F)
    np.testing.assert_allclose(fit.M_0, PAPER_M_0, rtol=0.02)
    np.testing.assert_allclose(fit.B_0, PAPER_B_0, rtol=0.02)
    np.testing.assert_allclose(fit.K_0, PAPER_K_0, rtol=0.02)
    np.testing.assert_allclose(fit.x0, X0, atol=1e-4)


def test_single_axis_and_validation():
    x, v, a, F = _measured(3)
    fit = fit_endpoint_impedance(x[:, 0], v[:, 0], a[:, 0], F[:, 0], x0=X0[0])
    assert fit.K_0.shape == (1,)
    assert fit.K_0[0] == pytest.approx(PAPER_K_0[0], rel=0.02)
    with pytest.raises(ValueError):
        fit_endpoint_impedance(x, v, a, F[:-1])
    with pytest.raises(ValueError):
        fit_endpoint_impedance(x, np.zeros_like(v), a, F, x0=X0)
    bad = F.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError):
        fit_endpoint_impedance(x, v, a, bad)
