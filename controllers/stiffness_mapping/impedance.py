"""The task-space impedance of one axis, integrated exactly over a control period (Mapping paper eq. 1, 3).

Per axis (x, y decoupled: M_d, B_d, K_d are diagonal), with e = X_r - X_d the deviation of the compliant
reference from the task trajectory (m) and F the interaction force the patient applies to the robot (N):

    M_d e'' + B_d e' + K_d e = F,      X_r = X_d + e = X_d - Delta_X   (Delta_X = -e)

Sign: a push along +x moves the reference along +x (by F / K_d at rest): the robot yields in the direction
the patient pushes. The paper's eq. 1 with X_r = X_d - Delta_X reads the same when its F_ext is the force the
robot applies to the hand (the reaction of the sensor's reading); with F_ext the sensor's reading, the
printed signs would make the robot move against the push.

Over one period F, K_d, B_d are held (zero-order hold) and the linear ODE is solved in closed form, so the
result does not depend on how a run is chunked into periods of one length, and stays exact for any M_d,
K_d (no stability limit on dt). Units: kg, N s/m, N/m, m, m/s, s.
"""

from __future__ import annotations

import math

_SERIES = 1e-8  # |d| t^2 below this: the near-critical series replaces cosh/cos


def _transition(m: float, b: float, k: float, t: float) -> tuple[float, float, float, float]:
    """exp(A t) row-major for A = [[0, 1], [-k/m, -b/m]] (k, b >= 0)."""
    s = -0.5 * b / m
    d = s * s - k / m
    dt2 = d * t * t
    if abs(dt2) < _SERIES:
        es = math.exp(s * t)
        c, sh = es * (1.0 + 0.5 * dt2), es * t * (1.0 + dt2 / 6.0)
    elif d > 0.0:  # overdamped: exp((s +- q) t), both exponents <= 0
        q = math.sqrt(d)
        ep, em = math.exp((s + q) * t), math.exp((s - q) * t)
        c, sh = 0.5 * (ep + em), 0.5 * (ep - em) / q
    else:
        q = math.sqrt(-d)
        es = math.exp(s * t)
        c, sh = es * math.cos(q * t), es * math.sin(q * t) / q
    # e^{st}[c I + sh (A - s I)], A - s I = [[-s, 1], [-k/m, s]]
    return c - s * sh, sh, -k / m * sh, c + s * sh


def impedance_step(e: float, v: float, force: float, m: float, b: float, k: float, dt: float) -> tuple[float, float]:
    """(e, e') after dt (s) from (e, v) with the force (N) and m, b, k held; exact."""
    if not (m > 0.0 and b >= 0.0 and k >= 0.0 and dt >= 0.0):
        raise ValueError(f"impedance needs m > 0, b >= 0, k >= 0, dt >= 0 (got m={m}, b={b}, k={k}, dt={dt})")
    if k * dt * dt <= 1e-9 * m:  # no spring over this step (K_d -> 0): exact for k = 0
        if b * dt <= 1e-12 * m:
            return e + v * dt + 0.5 * force / m * dt * dt, v + force / m * dt
        beta = b / m
        decay = math.exp(-beta * dt)
        v_inf = force / b
        return e + v_inf * dt + (v - v_inf) * (1.0 - decay) / beta, v_inf + (v - v_inf) * decay
    p11, p12, p21, p22 = _transition(m, b, k, dt)
    e_eq = force / k
    de = e - e_eq
    return e_eq + p11 * de + p12 * v, p21 * de + p22 * v


def impedance_accel(e: float, v: float, force: float, m: float, b: float, k: float) -> float:
    """e'' (m/s^2) of the impedance ODE."""
    return (force - b * v - k * e) / m
