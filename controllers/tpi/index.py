"""Task performance index and the TPI stiffness law (TPI paper eq. 17-23).

Angles in degrees here (SCIENCE.md defines theta_e, R_a, R_p in degrees); stiffness in N m/rad;
a in 1/(deg^2 * N m/rad) so that a * h * K_d is dimensionless.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import expit



def _check_radii(R_a: float, R_p: float) -> None:
    if not 0 < R_a < R_p:
        raise ValueError(f"radii must satisfy 0 < R_a < R_p (got R_a = {R_a}, R_p = {R_p} deg)")


def calibrate_a(R_a: float, R_p: float, K_d_min: float) -> float:
    """a from a * K_d,min * h((R_a + R_p) / 2) - R_a = 0 (paper section IV-A): TPI = 0.5 midway when K_d = K_d,min.

    R_a, R_p in deg, K_d_min in N m/rad (> 0).
    """
    _check_radii(R_a, R_p)
    if not K_d_min > 0:
        raise ValueError("K_d_min must be positive")
    mid = 0.5 * (R_a + R_p)
    return R_a / (K_d_min * (mid * mid - R_a * R_a))


def tpi_index(theta_e_deg, K_d, R_a: float, R_p: float, a: float):
    """TPI = 1 / (1 + exp(a h K_d - R_a)), h = theta_e^2 - R_a^2 (eq. 17-19), in (0, 1).

    theta_e_deg: tracking error theta_jr - theta_j (deg, scalar or array); K_d (N m/rad); R_a, R_p (deg;
    R_p only enters through a, checked for R_a < R_p); a from :func:`calibrate_a`.
    Evaluated as expit(R_a - a h K_d), which never overflows.
    """
    _check_radii(R_a, R_p)
    if isinstance(theta_e_deg, (int, float)) and isinstance(K_d, (int, float)):  # scalar path of the loop
        x = R_a - a * (theta_e_deg * theta_e_deg - R_a * R_a) * K_d
        return 1.0 / (1.0 + math.exp(-x)) if x >= 0 else math.exp(x) / (1.0 + math.exp(x))
    th = np.asarray(theta_e_deg, dtype=float)
    h = th * th - R_a * R_a
    out = expit(R_a - a * h * np.asarray(K_d, dtype=float))
    return float(out) if out.ndim == 0 else out


def tpi_stiffness(tpi, K_d, human_stiffness, sigma_min: float, k_max: float):
    """K^TPI = sigma_min + (1 - TPI)(K_d - TPI * human_stiffness), clipped to [sigma_min, k_max] (eq. 20).

    human_stiffness = alpha * tau_h_hat / tau_ref + beta (N m/rad), the elbow model's map applied to the
    estimated human torque. All stiffnesses in N m/rad.
    """
    scalar = (int, float)
    if isinstance(tpi, scalar) and isinstance(K_d, scalar) and isinstance(human_stiffness, scalar):
        return min(max(sigma_min + (1.0 - tpi) * (K_d - tpi * human_stiffness), sigma_min), k_max)
    k = sigma_min + (1.0 - np.asarray(tpi, dtype=float)) * (np.asarray(K_d, dtype=float) - np.asarray(tpi) * human_stiffness)
    out = np.clip(k, sigma_min, k_max)
    return float(out) if out.ndim == 0 else out


def derived_mode(tpi: float, patient_threshold: float = 0.9, robot_threshold: float = 0.1) -> str:
    """Mode shown to the clinician: TPI > patient_threshold -> "patient_in_charge", TPI < robot_threshold ->
    "robot_in_charge", otherwise "cooperation"."""
    if tpi > patient_threshold:
        return "patient_in_charge"
    if tpi < robot_threshold:
        return "robot_in_charge"
    return "cooperation"


def rate_limit(current: float, target: float, max_rate: float, dt: float) -> float:
    """Move current toward target by at most max_rate * dt (units of current per second * s)."""
    step = max_rate * dt
    return current + min(max(target - current, -step), step)
