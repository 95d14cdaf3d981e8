"""Synthetic raw sEMG (SCIENCE.md §6): zero-mean band-limited Gaussian noise whose amplitude follows the
muscle activation, plus measurement noise and optional mains hum. Streams block by block with carried
filter state (``scipy.signal.sosfilt`` with ``zi``): any chunking of the same activation gives the same
samples as one call (tests/devices/sim/test_emg_synthesis.py).

Per channel c and sample k (mV):
    x[k] = rms_full · a_c[k] · s[k] + noise_rms · n[k] + hum · sin(2π f_mains k/f_s + φ_c)
where s is white Gaussian noise through a Butterworth band-pass (order 4, 20–450 Hz, upper edge clipped to
0.45·f_s) normalised to unit variance, n is white Gaussian noise (amplifier/electrode noise, 3 µV RMS
default), a_c the activation in [0, 1]. ``rms_full`` = 1 mV: RMS of the signal at full activation (a typical
biceps MVC amplitude is 0.5–2 mV).

Random numbers: one ``rng.standard_normal((n, 2·channels))`` draw per call, sample-major, so the stream does
not depend on the block size.

:func:`mvc_envelope` gives the value the runtime's envelope (band-pass 25–450 Hz 2nd order, rectify,
4 Hz 4th-order low-pass — SCIENCE.md §1) has at full activation: for a zero-mean Gaussian signal of RMS σ,
E|x| = σ·√(2/π), with σ the RMS after the conditioning band-pass, computed from the two filters' frequency
responses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import signal


@dataclass(frozen=True)
class EmgParams:
    rate_hz: float = 1000.0
    channels: tuple[str, ...] = ("biceps", "triceps")
    band_hz: tuple[float, float] = (20.0, 450.0)
    order: int = 4
    rms_full_mV: float = 1.0
    noise_rms_mV: float = 0.003
    hum_mV: float = 0.0  # amplitude of mains hum, off by default
    mains_hz: float = 50.0


@dataclass(frozen=True)
class EmgState:
    """zi: sosfilt state, shape (sections, 2, channels); sample: index of the next sample."""

    zi: np.ndarray
    sample: int = 0


@lru_cache(maxsize=16)
def _band_pass(rate_hz: float, low: float, high: float, order: int) -> tuple[np.ndarray, float]:
    """SOS of the synthesis band-pass and its white-noise gain (RMS out / RMS in)."""
    high = min(high, 0.45 * rate_hz)
    sos = signal.butter(order, [low, high], btype="bandpass", fs=rate_hz, output="sos")
    impulse = np.zeros(int(4 * rate_hz))
    impulse[0] = 1.0
    h = signal.sosfilt(sos, impulse)
    return sos, float(np.sqrt(np.sum(h * h)))


def synthesis_filter(params: EmgParams) -> tuple[np.ndarray, float]:
    return _band_pass(params.rate_hz, params.band_hz[0], params.band_hz[1], params.order)


def initial_state(params: EmgParams, rng: np.random.Generator, warmup_s: float = 0.5) -> EmgState:
    """Filter state already in steady state: ``warmup_s`` of noise run through the band-pass."""
    sos, _ = synthesis_filter(params)
    n_ch = len(params.channels)
    zi = np.zeros((sos.shape[0], 2, n_ch))
    n = int(warmup_s * params.rate_hz)
    if n > 0:
        _, zi = signal.sosfilt(sos, rng.standard_normal((n, n_ch)), axis=0, zi=zi)
    return EmgState(zi=zi, sample=0)


def step(params: EmgParams, state: EmgState, activation: np.ndarray,
         rng: np.random.Generator) -> tuple[np.ndarray, EmgState]:
    """Synthesise ``len(activation)`` samples. activation: (n, channels) in [0, 1] → samples (n, channels) mV."""
    activation = np.asarray(activation, dtype=float)
    n, n_ch = activation.shape
    sos, gain = synthesis_filter(params)
    draws = rng.standard_normal((n, 2 * n_ch))
    band, zf = signal.sosfilt(sos, draws[:, :n_ch], axis=0, zi=state.zi)
    x = (params.rms_full_mV / gain) * band * np.clip(activation, 0.0, 1.0)
    x += params.noise_rms_mV * draws[:, n_ch:]
    if params.hum_mV:
        x += hum(params, state.sample, n)
    return x, EmgState(zi=zf, sample=state.sample + n)


def hum(params: EmgParams, start: int, n: int) -> np.ndarray:
    """The mains hum :func:`step` adds to samples start … start + n − 1: (n, channels) mV."""
    k = start + np.arange(n)
    phases = np.arange(len(params.channels)) * 0.7  # electrodes pick the hum up with different phases
    return params.hum_mV * np.sin(2.0 * math.pi * params.mains_hz * k[:, None] / params.rate_hz + phases[None, :])


@lru_cache(maxsize=32)  # ≈ 15 ms per call, and a device describes itself again after every configure
def mvc_envelope(params: EmgParams, band_hz: tuple[float, float] = (25.0, 450.0), order: int = 2,
                 n_freq: int = 1 << 15) -> float:
    """Mean sEMG envelope (mV) at full activation after the runtime's conditioning (SCIENCE.md §1).

    σ² = rms_full² · ⟨|H_s|²|H_c|²⟩/⟨|H_s|²⟩ + noise² · ⟨|H_c|²⟩ (⟨⟩: mean over 0…f_s/2, the variance of
    filtered white noise), envelope = σ·√(2/π) (mean of |x| for Gaussian x; the 4 Hz low-pass has unit DC
    gain). Hum is assumed off or notched out.
    """
    sos_s, _ = synthesis_filter(params)
    high = min(band_hz[1], 0.45 * params.rate_hz)
    sos_c = signal.butter(order, [band_hz[0], high], btype="bandpass", fs=params.rate_hz, output="sos")
    _, hs = signal.sosfreqz(sos_s, worN=n_freq)
    _, hc = signal.sosfreqz(sos_c, worN=n_freq)
    ps, pc = np.abs(hs) ** 2, np.abs(hc) ** 2
    var = params.rms_full_mV**2 * float(np.mean(ps * pc) / np.mean(ps)) + params.noise_rms_mV**2 * float(np.mean(pc))
    return math.sqrt(var) * math.sqrt(2.0 / math.pi)
