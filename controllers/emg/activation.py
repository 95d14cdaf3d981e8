"""Envelope -> normalised excitation u -> muscle activation a (SCIENCE.md section 1, steps 5-6)."""

from __future__ import annotations

import numpy as np

from .pipeline import envelope

A_MIN = -3.0
_SERIES_LIMIT = 1e-5  # below this |A| the two-term series is exact to ~1e-16


def normalise(env: np.ndarray, mvc) -> np.ndarray:
    """u = envelope / MVC clipped to [0, 1]. env (channels, n) or (n,); mvc scalar or (channels,), same unit."""
    e = np.asarray(env, dtype=float)
    m = np.asarray(mvc, dtype=float)
    if np.any(~np.isfinite(m)) or np.any(m <= 0):
        raise ValueError("MVC values must be positive and finite")
    if e.ndim >= 1 and m.ndim == 1:
        m = m[:, None] if e.ndim == 2 else m
    return np.clip(e / m, 0.0, 1.0)


def activation(u, A: float) -> np.ndarray:
    """a(u) = (e^{A u} - 1) / (e^{A} - 1), A in [-3, 0] (dimensionless; a(0) = 0, a(1) = 1, monotone).

    A = 0 is the linear limit a = u; for |A| < 1e-5 a series in A replaces the 0/0 quotient:
    a = u [1 + A (u - 1) / 2 + A^2 (u - 1)(2u - 1) / 12] + O(A^3).
    (TPI eq. 9 prints e^{u} in the denominator: erratum, PPC eq. 20 has this form.)
    """
    if not A_MIN <= A <= 0.0:
        raise ValueError(f"A = {A} is outside [{A_MIN}, 0]")
    x = np.asarray(u, dtype=float)
    if A == 0.0:  # the series below is exactly x * 1 there (A (u - 1) is ±0), without its five array ops
        return x * 1.0
    if abs(A) < _SERIES_LIMIT:
        return x * (1.0 + A * (x - 1.0) / 2.0 + A * A * (x - 1.0) * (2.0 * x - 1.0) / 12.0)
    return np.expm1(A * x) / np.expm1(A)


def mvc_from_trial(raw: np.ndarray, fs: float, percentile: float = 99.5, **config) -> np.ndarray:
    """MVC value per channel from a recorded maximum-contraction trial (same unit as the envelope).

    The given percentile (default 99.5) of the trial's envelope, robust to a single artefact spike.
    raw (channels, n) -> shape (channels,); raw (n,) -> 0-d array. config: envelope settings.
    """
    if not 0 < percentile <= 100:
        raise ValueError("percentile must be in (0, 100]")
    env = envelope(raw, fs, **config)
    value = np.percentile(env, percentile, axis=-1)
    if np.any(value <= 0):
        raise ValueError("MVC trial has no activity")
    return np.asarray(value)
