"""The exact (zero-order-hold) impedance step against scipy's solve_ivp and the analytic step response."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.stiffness_mapping import impedance_step


def run(e, v, force, m, b, k, dt, n):
    out = []
    for _ in range(n):
        e, v = impedance_step(e, v, force, m, b, k, dt)
        out.append((e, v))
    return np.array(out)


@pytest.mark.parametrize("m, b, k", [(1.0, 28.5, 317.0), (1.0, 100.0, 300.0), (0.5, 2.0 * math.sqrt(200.0 * 0.5), 200.0),
                                     (2.0, 0.0, 50.0), (1.0, 5.0, 0.0), (1.0, 0.0, 0.0), (0.2, 1e-6, 1e4)])
def test_matches_solve_ivp(m, b, k):
    dt, n, force = 0.002, 600, 7.5
    got = run(0.01, -0.2, force, m, b, k, dt, n)
    t = dt * np.arange(1, n + 1)
    ref = solve_ivp(lambda _, x: [x[1], (force - b * x[1] - k * x[0]) / m], (0.0, t[-1]), [0.01, -0.2], t_eval=t,
                    method="DOP853", rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(got, ref.y.T, rtol=1e-7, atol=1e-8)


def test_analytic_step_response():
    """Underdamped unit step from rest: e = (F/K)(1 - e^{-z w t}(cos w_d t + z/sqrt(1-z^2) sin w_d t))."""
    m, k, z, force = 1.0, 400.0, 0.8, 12.0
    b = 2.0 * z * math.sqrt(k * m)
    w = math.sqrt(k / m)
    wd = w * math.sqrt(1 - z * z)
    t = 0.002 * np.arange(1, 501)
    got = run(0.0, 0.0, force, m, b, k, 0.002, 500)[:, 0]
    ref = force / k * (1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t)))
    np.testing.assert_allclose(got, ref, atol=1e-12)
    assert got[-1] == pytest.approx(force / k, rel=1e-5)  # at rest a push F yields F / K


def test_chunked_equals_batch():
    """Exact ZOH: n steps of dt equal one step of n dt with the same held force (any chunking)."""
    for m, b, k in ((1.0, 28.5, 317.0), (1.0, 80.0, 300.0), (1.0, 0.0, 0.0), (1.0, 3.0, 0.0)):
        e, v = 0.003, 0.05
        for _ in range(10):
            e, v = impedance_step(e, v, -4.0, m, b, k, 0.002)
        e1, v1 = impedance_step(0.003, 0.05, -4.0, m, b, k, 0.02)
        assert e == pytest.approx(e1, rel=1e-10, abs=1e-14) and v == pytest.approx(v1, rel=1e-10, abs=1e-14)


def test_refuses_non_physical_coefficients():
    with pytest.raises(ValueError):
        impedance_step(0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.002)
    with pytest.raises(ValueError):
        impedance_step(0.0, 0.0, 1.0, 1.0, -1.0, 1.0, 0.002)
