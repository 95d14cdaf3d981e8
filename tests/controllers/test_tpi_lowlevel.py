"""Low-level blocks of the TPI controller against scipy references and the backstepping Lyapunov function."""

import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from controllers.tpi import (
    BacksteppingGains,
    ImpedanceState,
    PvsedPlant,
    ReferenceFilterState,
    backstepping_control,
    human_torque_estimate,
    impedance_step,
    reference_filter_step,
    torque_observer_seed,
    torque_observer_step,
)

from .pvsed_sim import rk4

PLANT = PvsedPlant()


def test_human_torque_estimate_inverts_the_plant():
    x = (0.7, 0.4, 0.9, -0.2)
    for tau_1, tau_h, K in ((2.0, 1.5, 20.0), (-1.0, -3.0, 100.0)):
        _, acc, _, _ = PLANT.derivatives(x, tau_1, tau_h, K)
        assert human_torque_estimate(PLANT, x[0], x[1], acc, x[2], K) == pytest.approx(tau_h, abs=1e-12)


def test_torque_observer_is_the_low_passed_human_torque():
    """Open-loop plant under an arbitrary motor torque and a human torque: the estimate equals the human
    torque through H = w^2 / (s^2 + 2 zeta w s + w^2), computed independently with scipy.signal.lsim."""
    dt, T, K, omega = 1e-3, 3.0, 30.0, 2 * math.pi * 15
    t = np.arange(0, T, dt)
    tau_h = 2.0 * np.sin(2 * np.pi * 0.7 * t) + 1.0 * (t > 1.0)
    tau_1 = 3.0 + 1.5 * np.sin(2 * np.pi * 2.3 * t)
    x = (0.5, 0.0, 0.5 + PLANT.gravity(0.5) / K, 0.0)
    obs = torque_observer_seed(PLANT, x[0], x[1], x[2], K)
    est = []
    for k in range(len(t)):
        e, obs = torque_observer_step(PLANT, obs, x[0], x[1], x[2], K, dt, omega)
        est.append(e)
        for _ in range(4):
            x = rk4(lambda s: PLANT.derivatives(s, tau_1[k], tau_h[k], K), x, dt / 4)
    H = signal.lti([omega ** 2], [1, 2 * math.sqrt(0.5) * omega, omega ** 2])
    _, ref, _ = signal.lsim(H, tau_h, t, interp=False)
    err = np.abs(np.array(est) - ref)
    assert err.max() < 0.03  # largest right after the 1 N m step, from the sampled filter input
    assert np.concatenate([err[:990], err[1100:]]).max() < 0.01  # 0.3 % of the 3 N m peak


@pytest.mark.parametrize("K_m", [16.95, 60.0, 119.49])
def test_impedance_step_response_matches_scipy(K_m):
    M_m, v_m, tau, dt = 0.0967, 0.7, 3.0, 1e-3
    t = np.arange(0, 1.5, dt)
    s = ImpedanceState()
    delta = []
    for _ in t:
        delta.append(s.delta)
        s = impedance_step(s, tau, dt, M_m, K_m, v_m)
    sys = signal.lti([tau], [M_m, v_m * math.sqrt(K_m), K_m])
    _, ref = sys.step(T=t)
    assert np.max(np.abs(np.array(delta) - ref)) < 1e-6
    # yields in the direction of the push, by tau / K at rest
    assert delta[-1] == pytest.approx(tau / K_m, rel=1e-3) and delta[-1] > 0


def _run_reference_filter(u, du, dt, p):
    s = ReferenceFilterState(u[0], du[0], 0.0, 0.0)
    ys = []
    for uk, duk in zip(u, du):
        ys.append(s)
        s = reference_filter_step(s, uk, duk, dt, p)
    return ys


def test_reference_filter_follows_ramps_and_gives_consistent_derivatives():
    dt, p = 1e-3, 60.0
    t = np.arange(0, 2.0, dt)
    u, du = 0.3 + 0.8 * t, 0.8 * np.ones_like(t)
    ys = _run_reference_filter(u, du, dt, p)
    assert max(abs(s.y - uk) for s, uk in zip(ys, u)) < 1e-9  # ramp with matched initial rate: exact
    w = 1.5
    u, du = 0.8 + 0.6 * np.sin(w * t), 0.6 * w * np.cos(w * t)
    ys = _run_reference_filter(u, du, dt, p)
    y = np.array([s.y for s in ys])
    assert np.max(np.abs(y - u)[500:]) < 6 * (w / p) ** 2 * 0.6 * 1.2
    for name, higher in (("y", "y1"), ("y1", "y2")):
        a, b = np.array([getattr(s, name) for s in ys]), np.array([getattr(s, higher) for s in ys])
        assert np.max(np.abs(np.gradient(a, dt) - b)[500:-5]) < 1e-4 * (1 + np.max(np.abs(b[500:])))
    # the derivatives approach those of the input (y''' also carries the 1 kHz ripple of the sampled rate,
    # which reaches the motor torque only through the tiny J_1)
    y2, y3 = np.array([s.y2 for s in ys]), np.array([s.y3 for s in ys])
    assert np.max(np.abs(y2 + 0.6 * w ** 2 * np.sin(w * t))[500:]) < 0.02 * 0.6 * w ** 2
    assert np.max(np.abs(y3 + 0.6 * w ** 3 * np.cos(w * t))[500:]) < 0.08 * 0.6 * w ** 3


# --- backstepping: V = (e^2 + delta^2 + Ups^2 + Gam^2) / 2 must not increase (tau_h = 0) ----------------

def _ref(t, c=0.8, A=0.6, w=1.5):
    return (c + A * math.sin(w * t), A * w * math.cos(w * t), -A * w ** 2 * math.sin(w * t),
            -A * w ** 3 * math.cos(w * t), A * w ** 4 * math.sin(w * t))


def _K_const(t):
    return 40.0, 0.0, 0.0


def _K_varying(t):
    return 60.0 + 40.0 * math.sin(2 * t), 80.0 * math.cos(2 * t), -160.0 * math.sin(2 * t)


@pytest.mark.parametrize("gains", [BacksteppingGains(), BacksteppingGains(30.0, 30.0, 100.0, 50.0)],
                         ids=["paper", "default"])
@pytest.mark.parametrize("K_of_t", [_K_const, _K_varying], ids=["K const", "K varying"])
def test_lyapunov_function_is_non_increasing(gains, K_of_t):
    def control(t, x):
        K, dK, ddK = K_of_t(t)
        return backstepping_control(PLANT, gains, K, x, _ref(t), dK, ddK), K

    def rhs(t, x):
        r, K = control(t, x)
        return PLANT.derivatives(x, r.tau_1, 0.0, K)

    x0 = [0.3, 0.0, 0.3 + PLANT.gravity(0.3) / 40.0, 0.0]
    sol = solve_ivp(rhs, (0.0, 6.0), x0, method="LSODA", rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.success
    ts = np.linspace(0.0, 6.0, 3001)
    res = [control(t, sol.sol(t))[0] for t in ts]
    V = np.array([r.lyapunov for r in res])
    assert np.all(np.diff(V) <= 1e-9 * (1 + V[:-1]))
    assert V[-1] < 1e-3 * V[0]
    # and its rate is the negative definite form -k1 e^2 - k2 delta^2 - k3 Ups^2 - k4 Gam^2
    Vdot = np.array([-(gains.k1 * r.e ** 2 + gains.k2 * r.delta ** 2 + gains.k3 * r.upsilon ** 2
                       + gains.k4 * r.gamma ** 2) for r in res])
    fine = np.linspace(2.0, 2.5, 2001)
    Vf = np.array([control(t, sol.sol(t))[0].lyapunov for t in fine])
    Vdf = np.interp(fine, ts, Vdot)
    assert np.max(np.abs(np.gradient(Vf, fine) - Vdf)[2:-2]) < 1e-3 * np.max(np.abs(Vdf)) + 1e-9


def test_backstepping_tracks_at_1_khz_zero_order_hold():
    gains, K, dt = BacksteppingGains(30.0, 30.0, 100.0, 50.0), 40.0, 1e-3
    r0 = _ref(0.0)
    x = (r0[0], r0[1], r0[0] + PLANT.gravity(r0[0]) / K, 0.0)
    errs = []
    for k in range(4000):
        r = backstepping_control(PLANT, gains, K, x, _ref(k * dt))
        errs.append(abs(r.e))
        x = rk4(lambda s: PLANT.derivatives(s, r.tau_1, 0.0, K), x, dt)
    assert max(errs[500:]) < math.radians(0.05)
