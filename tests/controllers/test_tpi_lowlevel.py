"""Low-level blocks of the TPI controller against scipy references and the backstepping Lyapunov function."""

import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from controllers.tpi import (
    BacksteppingGains,
    BacksteppingLimits,
    CatchUpState,
    ImpedanceState,
    PvsedPlant,
    ReferenceFilterState,
    backstepping_control,
    catch_up_step,
    human_torque_estimate,
    impedance_step,
    reference_filter_step,
    soft_clip,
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


@pytest.mark.parametrize("gains", [BacksteppingGains(), BacksteppingGains(30.0, 30.0, 100.0, 50.0),
                                   BacksteppingGains(10.0, 10.0, 100.0, 50.0, 50.0)],
                         ids=["paper", "stiff", "default (weighted)"])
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
    V = np.array([r.lyapunov_weighted(gains.w) for r in res])
    assert np.all(np.diff(V) <= 1e-9 * (1 + V[:-1]))
    assert V[-1] < 1e-3 * V[0]
    # and its rate is the negative definite form -k1 e^2 - k2 delta^2 - k3 Ups^2 - k4 Gam^2
    Vdot = np.array([-(gains.k1 * r.e ** 2 + gains.k2 * r.delta ** 2 + gains.w * gains.k3 * r.upsilon ** 2
                       + gains.w * gains.k4 * r.gamma ** 2) for r in res])
    fine = np.linspace(2.0, 2.5, 2001)
    Vf = np.array([control(t, sol.sol(t))[0].lyapunov_weighted(gains.w) for t in fine])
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


# --- device limits, measured spring torque, start-up ----------------------------------------------------

def test_soft_clip_is_a_smooth_saturation():
    L = 0.35
    x = np.linspace(-4 * L, 4 * L, 4001)
    v = np.array([soft_clip(float(xi), L) for xi in x])
    assert np.all(np.abs(v[:, 0]) <= L * (1 + 1e-12)) and np.all(np.diff(v[:, 0]) > -1e-12)  # bounded, monotonic
    assert np.allclose(v[::-1, 0], -v[:, 0])  # odd
    inner = np.abs(x) <= 0.6 * L
    assert np.allclose(v[inner, 0], x[inner], rtol=0.01)  # the identity well inside the limit
    h = x[1] - x[0]  # the returned derivatives are those of the returned value
    assert np.max(np.abs(np.gradient(v[:, 0], h) - v[:, 1])[1:-1]) < 1e-4
    assert np.max(np.abs(np.gradient(v[:, 1], h) - v[:, 2])[1:-1]) < 1e-2 * np.abs(v[:, 2]).max()
    assert soft_clip(3.0, math.inf) == (3.0, 1.0, 0.0)


def test_an_end_stop_contact_is_not_a_human_push():
    """The spring torque the link gets includes the VSA's end stops (stiff beyond 25 deg). With the measured
    spring torque the estimate stays the human torque; with K (th_1 - th_j) it reads the stop as a push."""
    dt, K, omega, limit, k_stop = 1e-3, 16.95, 2 * math.pi * 15, math.radians(25), 200.0
    t = np.arange(0, 2.0, dt)
    tau_h = 1.0 * np.sin(2 * np.pi * 0.5 * t)
    tau_1 = 12.0 * np.minimum(t, 1.0)  # drives the spring into its stop

    def spring(x):
        d = x[2] - x[0]
        return K * d + k_stop * max(abs(d) - limit, 0.0) * math.copysign(1.0, d)

    def rhs(x, k):
        s = spring(x)
        return (x[1], (s + tau_h[k] - PLANT.B_j * x[1] - PLANT.gravity(x[0])) / PLANT.J_j,
                x[3], (tau_1[k] - PLANT.B_1 * x[3] - s) / PLANT.J_1)

    x = (0.5, 0.0, 0.5 + PLANT.gravity(0.5) / K, 0.0)
    measured = torque_observer_seed(PLANT, x[0], x[1], x[2], K, spring(x))
    linear = torque_observer_seed(PLANT, x[0], x[1], x[2], K)
    est_m, est_l, stop = [], [], []
    for k in range(len(t)):
        e, measured = torque_observer_step(PLANT, measured, x[0], x[1], x[2], K, dt, omega, spring(x))
        f, linear = torque_observer_step(PLANT, linear, x[0], x[1], x[2], K, dt, omega)
        est_m.append(e), est_l.append(f), stop.append(spring(x) - K * (x[2] - x[0]))
        for _ in range(4):
            x = rk4(lambda s: rhs(s, k), x, dt / 4)
    H = signal.lti([omega ** 2], [1, 2 * math.sqrt(0.5) * omega, omega ** 2])
    _, ref, _ = signal.lsim(H, tau_h, t, interp=False)
    in_stop = np.array(stop) > 1.0
    assert in_stop.mean() > 0.2
    assert np.abs(np.array(est_m) - ref).max() < 0.05
    assert np.abs(np.array(est_l) - ref)[in_stop].max() > 5.0  # the old reading: a phantom push


def test_the_limits_bound_what_the_position_loop_demands():
    K, z, gains = 16.95, (0.5, 0.0, 0.5, 0.0), BacksteppingGains(10.0, 10.0, 100.0, 50.0, 50.0)
    lim = BacksteppingLimits(spring_torque=34.0, deflection=math.radians(20), motor_torque=5.0)
    far = (0.5 + math.radians(30), 0.0, 0.0, 0.0, 0.0)  # 30 deg of link error
    free = backstepping_control(PLANT, gains, K, z, far)
    held = backstepping_control(PLANT, gains, K, z, far, limits=lim)
    assert free.theta_1_desired - z[0] > math.radians(60)  # unlimited: beyond the 25 deg end stops
    assert 0 < held.theta_1_desired - z[0] <= math.radians(20) + 1e-12
    assert held.tau_1 == 5.0 and held.saturated and held.tau_1_unsaturated > 5.0
    # inside the limits the limited law is the law
    near = (0.5 + math.radians(0.5), 0.0, 0.0, 0.0, 0.0)
    a, b = backstepping_control(PLANT, gains, K, z, near), backstepping_control(PLANT, gains, K, z, near, limits=lim)
    assert b.tau_1_unsaturated == pytest.approx(a.tau_1, rel=0.01)
    assert b.theta_1_desired - z[0] == pytest.approx(a.theta_1_desired - z[0], rel=0.005)  # 9 deg of 20 deg


def test_catch_up_closes_the_gap_without_overshoot_at_a_bounded_speed():
    dt, T, v_max = 2e-3, 0.3, math.radians(30)
    s = CatchUpState(math.radians(-40), 0.5)  # behind the healthy arm and moving away from it
    offsets, rates = [], []
    for _ in range(int(4.0 / dt)):
        s = catch_up_step(s, dt, T, v_max)
        offsets.append(s.offset), rates.append(s.rate)
    offsets, rates = np.array(offsets), np.array(rates)
    assert np.all(np.abs(rates) <= v_max + 1e-12)
    assert np.all(offsets <= 1e-12) and abs(offsets[-1]) < 1e-4  # never beyond the target, and there
    # inside the limit it is the critically damped o'' = -2 o' / T - o / T^2
    sol = solve_ivp(lambda t, y: [y[1], -2 * y[1] / T - y[0] / T ** 2], (0, 1.0), [0.05, 0.0],
                    rtol=1e-10, atol=1e-12, dense_output=True)
    s, got = CatchUpState(0.05, 0.0), []
    for _ in range(500):
        s = catch_up_step(s, dt, T, v_max)
        got.append(s.offset)
    assert np.allclose(got, sol.sol(np.arange(1, 501) * dt)[0], atol=1e-9)
