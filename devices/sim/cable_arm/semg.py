"""Streaming raw sEMG of the affected arm from per-sample activations, with the model and the synthesis of
``devices.sim.patient.emg`` (x = rms_full·a·s + noise·n + hum).

The band-limited carrier s and the additive part (electrode noise and hum) do not depend on the
activation, so they are synthesised ahead, a second at a time, by ``emg.step`` itself (the carrier with
a = 1 and no noise or hum, the additive part with rms_full = 0); each block then costs one multiply–add.
``emg.step`` on every 20-sample block would spend most of the simulator's time in the filter's per-call
overhead. Any block size gives the same samples (the carrier is drawn in fixed chunks).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from devices.sim.patient import emg

CHUNK = 1000  # samples synthesised ahead at a time


@dataclass(frozen=True)
class SemgState:
    """carrier: samples of rms_full·s not used yet (n, channels) mV; additive: noise + hum, same shape;
    the two synthesis filter states."""

    carrier: np.ndarray
    additive: np.ndarray
    carrier_filter: emg.EmgState
    additive_filter: emg.EmgState


def _parts(params: emg.EmgParams) -> tuple[emg.EmgParams, emg.EmgParams]:
    return (replace(params, noise_rms_mV=0.0, hum_mV=0.0), replace(params, rms_full_mV=0.0))


def initial_state(params: emg.EmgParams, rng: np.random.Generator) -> SemgState:
    n_ch = len(params.channels)
    empty = np.zeros((0, n_ch))
    return SemgState(carrier=empty, additive=empty, carrier_filter=emg.initial_state(params, rng),
                     additive_filter=emg.initial_state(params, rng))


def step(params: emg.EmgParams, state: SemgState, activation: np.ndarray,
         rng: np.random.Generator) -> tuple[np.ndarray, SemgState]:
    """Samples (n, channels) mV for activations (n, channels) in [0, 1] (clipped)."""
    activation = np.asarray(activation, dtype=float)
    n = len(activation)
    state = _ahead(params, state, n, rng)
    samples = state.carrier[:n] * np.clip(activation, 0.0, 1.0) + state.additive[:n]
    return samples, replace(state, carrier=state.carrier[n:], additive=state.additive[n:])


def _ahead(params: emg.EmgParams, state: SemgState, n: int, rng: np.random.Generator) -> SemgState:
    """``state`` with at least n samples synthesised ahead (in whole chunks, so that the draws do not depend
    on when they are made)."""
    if len(state.carrier) >= n:
        return state
    carrier_params, additive_params = _parts(params)
    chunks = -(-(n - len(state.carrier)) // CHUNK)
    ones = np.ones((chunks * CHUNK, len(params.channels)))
    more_carrier, carrier_filter = emg.step(carrier_params, state.carrier_filter, ones, rng)
    more_additive, additive_filter = emg.step(additive_params, state.additive_filter, ones, rng)
    return SemgState(carrier=np.concatenate([state.carrier, more_carrier]),
                     additive=np.concatenate([state.additive, more_additive]),
                     carrier_filter=carrier_filter, additive_filter=additive_filter)


def retune(old: emg.EmgParams, new: emg.EmgParams, state: SemgState, keep: int,
           rng: np.random.Generator) -> SemgState:
    """``state`` for synthesis with ``new`` (other mains hum; the same rate, band and channels) from the
    ``keep``-th sample ahead on: the first ``keep`` samples stay as ``old`` makes them (synthesised now if
    they are not yet), the later ones buffered ahead get the new hum (the carrier has no hum, and the
    additive part is linear in it)."""
    if (old.hum_mV, old.mains_hz) == (new.hum_mV, new.mains_hz):
        return state
    state = _ahead(old, state, keep, rng)
    n = len(state.additive) - keep
    if n <= 0:
        return state
    start = state.additive_filter.sample - n  # sample index of the first retuned one
    additive = state.additive.copy()
    additive[keep:] += _hum(new, start, n) - _hum(old, start, n)
    return replace(state, additive=additive)


def _hum(params: emg.EmgParams, start: int, n: int) -> np.ndarray:
    """The mains hum ``emg.step`` adds to samples start … start + n − 1: (n, channels) mV (the synthesis with
    no signal and no noise; its random draws are thrown away)."""
    quiet = replace(params, rms_full_mV=0.0, noise_rms_mV=0.0)
    throwaway = np.random.default_rng(0)
    zero = replace(emg.initial_state(quiet, throwaway, warmup_s=0.0), sample=start)
    return emg.step(quiet, zero, np.zeros((n, len(params.channels))), throwaway)[0]
