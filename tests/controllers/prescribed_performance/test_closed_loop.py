"""The PPC law in lockstep with the cable-arm simulator and its virtual patient (``closed_loop.py``).

The paper's two trials on a passive ("involuntary") moderate patient, 16 s each (6 s approach, then the
circle): fixed assistance (no adaptation) with rho_inf in {0.1, 0.4, 0.7} m, and adaptive impedance with
fixed Phi in {0.1, 0.5, 0.9}. Statistics from 8 s on (on the circle).
"""

import numpy as np
import pytest

from .closed_loop import run

SECONDS, FROM = 16.0, 8.0
_RUNS: dict = {}


def fixed(rho_inf):
    key = ("rho", rho_inf)
    if key not in _RUNS:
        _RUNS[key] = run(SECONDS, schedule="passive", delta_0=rho_inf, delta_1=rho_inf, phi_fixed=0.0,
                         adaptation=False)
    return _RUNS[key]


def adaptive(phi):
    key = ("phi", phi)
    if key not in _RUNS:
        _RUNS[key] = run(SECONDS, schedule="passive", phi_fixed=phi)
    return _RUNS[key]


def within_device_limits(r):
    assert np.all(np.isfinite(r.torque))
    assert np.all(np.abs(r.torque) <= np.array([40.0, 20.0]) + 1e-9)
    assert np.percentile(np.abs(r.torque[:, 0]), 99) < 0.75 * 40.0


@pytest.mark.parametrize("rho_inf", [0.1, 0.4, 0.7])
def test_error_stays_inside_the_prescribed_bound(rho_inf):
    r = fixed(rho_inf)
    within_device_limits(r)
    assert not r.violation.any()
    assert np.all(np.abs(r.e) < r.bound[:, None])  # e(0) = 0: the task starts where the arm is
    assert np.all(np.abs(r.e[r.after(FROM)]) < rho_inf)


def test_tracking_error_grows_with_rho_inf():
    err = [np.linalg.norm(fixed(rho).e[fixed(rho).after(FROM)], axis=1).mean()
           for rho in (0.1, 0.4, 0.7)]
    assert err[0] < err[1] < err[2]
    assert err[0] < 0.01  # the tight bound tracks within a centimetre


@pytest.mark.parametrize("phi", [0.1, 0.5, 0.9])
def test_adaptive_impedance_stays_positive_definite_and_inside_the_bound(phi):
    r = adaptive(phi)
    within_device_limits(r)
    assert not r.violation.any()
    assert r.K_a.min() > 0 and r.D_a.min() > 0  # Lemma 2 (diagonal K_a, D_a)
    assert r.tank.min() >= 0


def test_stiffness_and_damping_fall_and_error_grows_as_phi_grows():
    stats = []
    for phi in (0.1, 0.5, 0.9):
        r = adaptive(phi)
        m = r.after(FROM)
        stats.append((r.K[m].mean(), r.D[m].mean(), np.linalg.norm(r.e[m], axis=1).mean()))
    (K1, D1, e1), (K5, D5, e5), (K9, D9, e9) = stats
    assert K1 > K5 > K9 and D1 > D5 > D9
    assert e1 < e5 < e9
