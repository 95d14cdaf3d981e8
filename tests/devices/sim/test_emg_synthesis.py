"""Synthetic sEMG: streaming = batch, amplitude, spectrum, hum, and the full-activation envelope."""

import math

import numpy as np
import pytest
from scipy import signal

from devices.sim.patient import emg
from devices.sim.pvsed.patient import CurlTask, HealthyArm, Subject, healthy_activation

FS = 1000.0


def synth(params, activation, seed=3, chunks=None):
    rng = np.random.default_rng(seed)
    state = emg.initial_state(params, rng)
    if chunks is None:
        return emg.step(params, state, activation, rng)[0]
    out, start = [], 0
    for size in chunks:
        x, state = emg.step(params, state, activation[start:start + size], rng)
        out.append(x)
        start += size
    return np.concatenate(out)


def test_chunked_equals_batch():
    params = emg.EmgParams(hum_mV=0.05)
    n = 3000
    activation = np.column_stack([np.linspace(0, 1, n), np.linspace(1, 0, n)])
    batch = synth(params, activation)
    chunks = [1, 19, 20, 7, 953, 1000, 1000]
    assert sum(chunks) == n
    np.testing.assert_allclose(synth(params, activation, chunks=chunks), batch, rtol=0, atol=1e-12)


def test_amplitude_follows_activation_and_is_zero_mean():
    params = emg.EmgParams()
    n = 20000
    for level in (0.1, 0.5, 1.0):
        x = synth(params, np.full((n, 2), level))
        rms = np.sqrt(np.mean(x**2, axis=0))
        expected = math.sqrt((params.rms_full_mV * level) ** 2 + params.noise_rms_mV**2)
        np.testing.assert_allclose(rms, expected, rtol=0.03)
        assert np.all(np.abs(np.mean(x, axis=0)) < 0.02 * expected)
    rest = synth(params, np.zeros((n, 2)))
    np.testing.assert_allclose(np.sqrt(np.mean(rest**2, axis=0)), params.noise_rms_mV, rtol=0.05)


def test_spectrum_is_20_to_450_hz():
    x = synth(emg.EmgParams(noise_rms_mV=0.0), np.ones((60000, 1)) * np.array([[1.0, 1.0]]))[:, 0]
    f, pxx = signal.welch(x, fs=FS, nperseg=1024)
    total = np.trapezoid(pxx, f)
    band = (f >= 20) & (f <= 450)
    assert np.trapezoid(pxx[band], f[band]) / total > 0.97
    assert np.trapezoid(pxx[f < 10], f[f < 10]) / total < 0.003


def test_hum_at_mains_frequency():
    params = emg.EmgParams(hum_mV=0.2, mains_hz=50.0, noise_rms_mV=0.0)
    x = synth(params, np.zeros((10000, 2)))[:, 0]
    spectrum = np.abs(np.fft.rfft(x))
    freqs = np.fft.rfftfreq(len(x), 1 / FS)
    assert freqs[np.argmax(spectrum)] == pytest.approx(50.0, abs=0.2)
    assert np.sqrt(np.mean(x**2)) == pytest.approx(0.2 / math.sqrt(2), rel=0.01)


def conditioned_envelope(x):
    """The runtime's pipeline as SCIENCE.md §1 states it, written independently with scipy."""
    band = signal.butter(2, [25, 450], btype="bandpass", fs=FS, output="sos")
    low = signal.butter(4, 4, btype="lowpass", fs=FS, output="sos")
    return signal.sosfilt(low, np.abs(signal.sosfilt(band, x, axis=0)), axis=0)


def test_mvc_envelope_matches_a_synthetic_full_activation_trial():
    params = emg.EmgParams()
    x = synth(params, np.ones((40000, 2)), seed=11)
    envelope = conditioned_envelope(x)[3000:]  # skip the filters' start-up
    value = emg.mvc_envelope(params)
    np.testing.assert_allclose(envelope.mean(axis=0), value, rtol=0.02)
    # the Gaussian-rectification argument: a bit below RMS·√(2/π) (25–450 Hz removes some power)
    assert 0.95 * math.sqrt(2 / math.pi) < value < math.sqrt(2 / math.pi)


def test_healthy_activation_rises_with_load_and_stays_in_range():
    subject, task = Subject(), CurlTask()
    t = np.arange(0, 12, 1 / FS)
    means = []
    for load in (0.0, 1.5, 2.5):
        a = healthy_activation(subject, HealthyArm(load_kg=load), task, t)
        assert a.shape == (len(t), 2)
        assert np.all((a >= 0) & (a <= 1))
        means.append(a[:, 0].mean())
        assert a[:, 1].mean() < a[:, 0].mean()  # curls against gravity: biceps work, triceps ≈ baseline
    assert means[0] < means[1] < means[2]
    assert 0.05 < means[0] < 0.2 and means[2] < 0.5
