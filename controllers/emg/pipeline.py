"""sEMG conditioning (SCIENCE.md section 1): [notch] -> band-pass -> full-wave rectification -> low-pass,
or, instead of rectification and low-pass, a moving RMS (the Mapping paper's envelope).

Batch (:func:`envelope`) and streaming (:func:`envelope_init` / :func:`envelope_step`, or the
:class:`EnvelopeFilter` wrapper) share one design and one initial condition, so block-by-block output equals
the batch output to floating-point tolerance. Signals are in the recording's unit (e.g. mV); the envelope
has the same unit. Time is the last axis.

Initial condition: the band-pass starts in its steady state for the first sample (scipy ``sosfilt_zi``
scaled by x[..., 0]) so that an electrode offset does not produce a start-up burst; the notch likewise;
the low-pass starts at rest (its input, a rectified band-passed signal, starts near zero).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

try:  # the C loop behind scipy.signal.sosfilt (its Python wrapper costs ~10x the filtering of a 20 ms block)
    from scipy.signal._sosfilt import _sosfilt as _sosfilt_kernel
except ImportError:  # another scipy layout: the public function, same results
    _sosfilt_kernel = None


@dataclass(frozen=True)
class EnvelopeConfig:
    """Pipeline settings (Hz). Defaults: PPC paper (2nd-order 25-450 Hz band-pass, 4th-order 4 Hz low-pass).

    band_high is clipped to 0.45 fs so that the design stays below Nyquist (e.g. 450 Hz at 1000 Hz).
    notch_hz: None (off, default), or the mains frequency (50 or 60); notch_q: its quality factor.
    method: "lowpass" (rectify + Butterworth low-pass, PPC) or "rms" (causal moving RMS over rms_window_s
    seconds, Mapping paper; the first window fills from zero).
    """

    band_low: float = 25.0
    band_high: float = 450.0
    band_order: int = 2
    lowpass_hz: float = 4.0
    lowpass_order: int = 4
    notch_hz: float | None = None
    notch_q: float = 30.0
    method: str = "lowpass"
    rms_window_s: float = 0.1


@dataclass(frozen=True)
class EnvelopeDesign:
    """Second-order sections of each stage for one sampling rate fs (Hz); notch None when off;
    rms_taps: moving-average taps of the RMS envelope (None for the low-pass method)."""

    fs: float
    bandpass: np.ndarray
    lowpass: np.ndarray
    notch: np.ndarray | None
    rms_taps: np.ndarray | None = None


def design(fs: float, **config) -> EnvelopeDesign:
    """Design the filters for sampling rate fs (Hz); config keys are :class:`EnvelopeConfig` fields."""
    cfg = EnvelopeConfig(**config)
    if fs <= 0:
        raise ValueError("fs must be positive")
    high = min(cfg.band_high, 0.45 * fs)
    if not 0 < cfg.band_low < high:
        raise ValueError(f"band-pass edges {cfg.band_low}-{high} Hz are invalid at fs = {fs} Hz")
    if not 0 < cfg.lowpass_hz < 0.5 * fs:
        raise ValueError("lowpass_hz must be in (0, fs/2)")
    bp = signal.butter(cfg.band_order, [cfg.band_low, high], btype="bandpass", fs=fs, output="sos")
    lp = signal.butter(cfg.lowpass_order, cfg.lowpass_hz, btype="lowpass", fs=fs, output="sos")
    notch = None
    if cfg.notch_hz is not None:
        if not 0 < cfg.notch_hz < 0.5 * fs:
            raise ValueError("notch_hz must be in (0, fs/2)")
        b, a = signal.iirnotch(cfg.notch_hz, cfg.notch_q, fs=fs)
        notch = signal.tf2sos(b, a)
    taps = None
    if cfg.method == "rms":
        n = int(round(cfg.rms_window_s * fs))
        if n < 1:
            raise ValueError("rms_window_s is shorter than one sample")
        taps = np.full(n, 1.0 / n)
    elif cfg.method != "lowpass":
        raise ValueError(f"method must be 'lowpass' or 'rms', got {cfg.method!r}")
    return EnvelopeDesign(float(fs), bp, lp, notch, taps)


@dataclass(frozen=True)
class EnvelopeState:
    """Filter memory per stage, (n_sections, channels, 2) for the IIR stages and (channels, taps - 1) for
    the RMS window; None before the first sample."""

    bandpass: np.ndarray | None = None
    lowpass: np.ndarray | None = None
    notch: np.ndarray | None = None
    rms: np.ndarray | None = None


def envelope_init() -> EnvelopeState:
    """State before any sample: the first block sets the steady-state initial condition."""
    return EnvelopeState()


def _steady_zi(sos: np.ndarray, x0: np.ndarray) -> np.ndarray:
    # sosfilt_zi is (n_sections, 2) for a unit step; scale per channel -> (n_sections, channels, 2)
    return signal.sosfilt_zi(sos)[:, None, :] * x0[None, :, None]


def sosfilt_block(sos: np.ndarray, x: np.ndarray, zi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.sosfilt(sos, x, axis=-1, zi=zi)`` for a float block x (channels, n) and its state zi
    (n_sections, channels, 2): scipy's own kernel on copies of x and zi (the same arithmetic, so the same
    numbers), without the per-call argument handling of the public function. Other shapes or dtypes
    take the public function."""
    if (_sosfilt_kernel is None or x.ndim != 2 or zi.shape != (sos.shape[0], x.shape[0], 2)
            or x.dtype != np.float64 or zi.dtype != np.float64 or sos.dtype != np.float64
            or sos.ndim != 2 or sos.shape[1] != 6 or not sos.flags.c_contiguous):
        return signal.sosfilt(sos, x, axis=-1, zi=zi)
    y = np.array(x, order="C")  # copies: the kernel filters in place
    z = np.array(np.moveaxis(zi, 0, 1), order="C")  # (channels, n_sections, 2), as the kernel wants it
    _sosfilt_kernel(sos, y, z)
    return y, np.moveaxis(z, 1, 0)


def fir_block(taps: np.ndarray, x: np.ndarray, zi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.lfilter(taps, [1.0], x, axis=-1, zi=zi)`` for a block x (channels, n) and its state zi
    (channels, len(taps) - 1): for an FIR scipy convolves each row (``np.convolve``) and adds zi to the first
    outputs; this does the same per row without ``apply_along_axis`` and the argument handling."""
    n, m = x.shape[1], len(taps) - 1
    full = np.empty((x.shape[0], n + m))
    for row, values in zip(full, x):
        row[:] = np.convolve(taps, values)
    full[:, :m] += zi
    return full[:, :n], full[:, n:]


def envelope_step(dsg: EnvelopeDesign, state: EnvelopeState, block: np.ndarray) -> tuple[np.ndarray, EnvelopeState]:
    """Filter one block of shape (channels, n) (or (n,) for one channel); returns (envelope, new_state)."""
    x = np.asarray(block, dtype=float)
    one_d = x.ndim == 1
    x2 = x[None, :] if one_d else x
    if x2.ndim != 2:
        raise ValueError("block must have shape (channels, n) or (n,)")
    if x2.shape[1] == 0:
        return (x2[0] if one_d else x2).copy(), state
    if state.bandpass is None:
        x0 = x2[:, 0]
        zi_notch = _steady_zi(dsg.notch, x0) if dsg.notch is not None else None
        zi_bp = _steady_zi(dsg.bandpass, x0)  # the notch has unit DC gain, so the band-pass sees x0 too
        zi_lp = np.zeros((dsg.lowpass.shape[0], x2.shape[0], 2))
        zi_rms = np.zeros((x2.shape[0], len(dsg.rms_taps) - 1)) if dsg.rms_taps is not None else None
        state = EnvelopeState(zi_bp, zi_lp, zi_notch, zi_rms)
    if state.bandpass.shape[1] != x2.shape[0]:
        raise ValueError(f"block has {x2.shape[0]} channels, the filter state {state.bandpass.shape[1]}")
    y = x2
    zn = None
    if dsg.notch is not None:
        y, zn = sosfilt_block(dsg.notch, y, state.notch)
    y, zb = sosfilt_block(dsg.bandpass, y, state.bandpass)
    if dsg.rms_taps is not None:
        # FIR of non-negative taps on squares: never negative, so the square root is safe
        ms, zr = fir_block(dsg.rms_taps, y * y, state.rms)
        y = np.sqrt(ms)
        return (y[0] if one_d else y), EnvelopeState(zb, state.lowpass, zn, zr)
    y, zl = sosfilt_block(dsg.lowpass, np.abs(y), state.lowpass)
    return (y[0] if one_d else y), EnvelopeState(zb, zl, zn, None)


def envelope(x: np.ndarray, fs: float, **config) -> np.ndarray:
    """Batch envelope of raw sEMG x, shape (channels, n) or (n,), time last; same unit as x."""
    dsg = design(fs, **config)
    out, _ = envelope_step(dsg, envelope_init(), x)
    return out


class EnvelopeFilter:
    """Streaming envelope: ``EnvelopeFilter(fs, **config).step(block)`` with block shape (channels, n).

    A thin stateful wrapper around the pure :func:`envelope_step` (for callers that own the object);
    the output of successive blocks concatenates to :func:`envelope` of the whole signal.
    """

    def __init__(self, fs: float, **config) -> None:
        self.design = design(fs, **config)
        self.state = envelope_init()

    def step(self, block: np.ndarray) -> np.ndarray:
        out, self.state = envelope_step(self.design, self.state, block)
        return out

    def reset(self) -> None:
        self.state = envelope_init()
