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
    n, n_ch = activation.shape
    carrier, additive = state.carrier, state.additive
    carrier_filter, additive_filter = state.carrier_filter, state.additive_filter
    if len(carrier) < n:
        carrier_params, additive_params = _parts(params)
        chunks = -(-(n - len(carrier)) // CHUNK)
        ones = np.ones((chunks * CHUNK, n_ch))
        more_carrier, carrier_filter = emg.step(carrier_params, carrier_filter, ones, rng)
        more_additive, additive_filter = emg.step(additive_params, additive_filter, ones, rng)
        carrier = np.concatenate([carrier, more_carrier])
        additive = np.concatenate([additive, more_additive])
    samples = carrier[:n] * np.clip(activation, 0.0, 1.0) + additive[:n]
    return samples, SemgState(carrier=carrier[n:], additive=additive[n:], carrier_filter=carrier_filter,
                              additive_filter=additive_filter)
