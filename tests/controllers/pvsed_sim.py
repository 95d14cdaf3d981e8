"""A minimal closed-loop PVSED simulation for controller tests (test code, not the project's simulator).

The nominal plant of controllers/tpi/plant.py integrated with RK4 sub-steps under a zero-order-hold
motor torque; the VSA stiffness follows its set-point with a first-order lag (the pivot's own loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.tpi import TpiInputs, TpiParams, initial_state, step


def rk4(f, x, h):
    k1 = f(x)
    k2 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k1)))
    k3 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k2)))
    k4 = f(tuple(a + h * b for a, b in zip(x, k3)))
    return tuple(a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4))


@dataclass
class Log:
    t: np.ndarray
    theta_j: np.ndarray
    theta_ref: np.ndarray
    theta_compliant: np.ndarray
    stiffness_setpoint: np.ndarray
    stiffness: np.ndarray
    tpi: np.ndarray
    tau_h_hat: np.ndarray
    tau_h: np.ndarray
    motor_torque: np.ndarray
    mode: list


def simulate(params: TpiParams, duration: float, reference, tau_h=lambda t, x: 0.0, K_d=5.0, dt=1e-3,
             substeps=2, vsa_time_constant=0.03, params_at=None) -> Log:
    """reference(t) -> (theta_ref, dtheta_ref); tau_h(t, x) -> human torque (N m); params_at(t) may switch
    the parameters (e.g. a forced mode) during the run."""
    plant = params.plant
    th0, _ = reference(0.0)
    K = params.sigma_min
    x = (th0, 0.0, th0 + plant.gravity(th0) / K, 0.0)  # at rest, spring holding the forearm
    state = initial_state(params)
    rows, modes = [], []
    blend = 1 - math.exp(-dt / vsa_time_constant)
    for k in range(int(round(duration / dt))):
        t = k * dt
        p = params_at(t) if params_at else params
        th_r, dth_r = reference(t)
        out, state = step(p, state, TpiInputs(x[0], x[1], x[2], x[3], K, th_r, dth_r, K_d=K_d), dt)
        th = tau_h(t, x)
        for _ in range(substeps):
            x = rk4(lambda s: plant.derivatives(s, out.motor_torque, th, K), x, dt / substeps)
        rows.append((t, x[0], th_r, out.theta_compliant, out.stiffness_setpoint, K, out.tpi, out.tau_h_hat, th,
                     out.motor_torque))
        modes.append(out.mode)
        K += blend * (out.stiffness_setpoint - K)
    a = np.array(rows)
    return Log(*(a[:, i] for i in range(a.shape[1])), modes)


def curl(t, period=4.0, lo=math.radians(10), hi=math.radians(110)):
    """A smooth elbow curl (rad, rad/s)."""
    amp, w = (hi - lo) / 2, 2 * math.pi / period
    return lo + amp * (1 - math.cos(w * t)), amp * w * math.sin(w * t)
