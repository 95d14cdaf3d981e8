"""sEMG pipeline: streaming == batch, bursts of the real recording, filter responses, activation."""

import numpy as np
import pytest
from scipy import signal

from controllers.emg import EnvelopeFilter, activation, design, detect_bursts, envelope, mvc_from_trial, normalise
from tests.data import BICEPS_EMG

FS = 1000.0

# Read by eye from a plot of the raw band-passed trace (and a 100 ms moving RMS of the raw signal):
# nine contractions, onset and end times in seconds.
VISIBLE_ONSETS = [1.4, 4.6, 7.9, 11.7, 14.5, 17.3, 20.3, 23.3, 26.4]
VISIBLE_ENDS = [2.4, 5.7, 9.1, 12.6, 15.6, 18.4, 21.5, 24.7, 27.7]


@pytest.fixture(scope="module")
def raw():
    return np.load(BICEPS_EMG).astype(float)


@pytest.mark.parametrize("config", [{}, {"notch_hz": 50.0}, {"method": "rms"}], ids=["lowpass", "notch", "rms"])
def test_streaming_equals_batch_on_real_recording(raw, config):
    x = np.stack([raw, -0.5 * raw[::-1] + 0.01])  # two channels, the second with an offset
    batch = envelope(x, FS, **config)
    f = EnvelopeFilter(FS, **config)
    rng = np.random.default_rng(1234)
    out, i = [], 0
    while i < x.shape[1]:
        n = int(rng.integers(1, 600))
        out.append(f.step(x[:, i:i + n]))
        i += n
    streamed = np.concatenate(out, axis=1)
    assert streamed.shape == batch.shape
    assert np.max(np.abs(streamed - batch)) < 1e-10


def test_single_channel_shape_and_empty_block(raw):
    env = envelope(raw, FS)
    assert env.shape == raw.shape
    f = EnvelopeFilter(FS)
    assert f.step(np.zeros((1, 0))).shape == (1, 0)
    assert np.allclose(f.step(raw[None, :100])[0], env[:100], atol=1e-12)


def _bursts(env):
    found = detect_bursts(env, FS)
    return list(found.onsets), list(found.ends)


def test_envelope_bursts_match_visible_contractions(raw):
    onsets, ends = _bursts(envelope(raw, FS))
    assert len(onsets) == len(VISIBLE_ONSETS) == 9
    for seen, found in zip(VISIBLE_ONSETS, onsets):
        assert -0.2 <= found - seen <= 0.6  # the 4 Hz low-pass and the threshold delay the onset
    for seen, found in zip(VISIBLE_ENDS, ends):
        assert abs(found - seen) <= 0.5
    assert envelope(raw, FS)[:200].max() < 0.01  # no start-up burst from the electrode offset


def test_bandpass_and_lowpass_edges_are_minus_3_db():
    d = design(FS)
    _, h = signal.sosfreqz(d.bandpass, worN=[25.0, 450.0, np.sqrt(25.0 * 450.0)], fs=FS)
    assert np.allclose(np.abs(h[:2]), 1 / np.sqrt(2), atol=1e-9)
    assert abs(np.abs(h[2]) - 1.0) < 1e-3
    _, h = signal.sosfreqz(d.lowpass, worN=[0.0, 4.0, 40.0], fs=FS)
    assert abs(np.abs(h[0]) - 1.0) < 1e-9
    assert abs(np.abs(h[1]) - 1 / np.sqrt(2)) < 1e-9
    assert 20 * np.log10(np.abs(h[2])) < -75  # 4th order: 80 dB per decade
    assert d.notch is None


def test_upper_edge_clipped_below_nyquist():
    d = design(500.0)
    _, h = signal.sosfreqz(d.bandpass, worN=[225.0], fs=500.0)
    assert abs(np.abs(h[0]) - 1 / np.sqrt(2)) < 1e-9


def test_notch_removes_mains():
    d = design(FS, notch_hz=50.0)
    _, h = signal.sosfreqz(d.notch, worN=[50.0, 100.0], fs=FS)
    assert np.abs(h[0]) < 1e-6 and np.abs(h[1]) > 0.98
    t = np.arange(0, 4.0, 1 / FS)
    hum = 0.2 * np.sin(2 * np.pi * 50 * t)
    assert envelope(hum, FS, notch_hz=50.0)[2000:].max() < 0.2 * envelope(hum, FS)[2000:].max()


def test_envelope_of_a_sinusoid_is_its_rectified_mean():
    # full-wave rectified A sin has mean 2A/pi; the 4 Hz low-pass keeps only that. The frequency is
    # incommensurate with fs so that the samples cover all phases of the sine.
    t = np.arange(0, 5.0, 1 / FS)
    env = envelope(0.3 * np.sin(2 * np.pi * 97.3 * t), FS)
    _, h = signal.sosfreqz(design(FS).bandpass, worN=[97.3], fs=FS)
    assert abs(env[3000:].mean() / (2 * 0.3 * np.abs(h[0]) / np.pi) - 1.0) < 2e-3


def test_rms_envelope_of_a_sinusoid():
    # RMS of A sin is A / sqrt(2) once the 100 ms window is full
    t = np.arange(0, 2.0, 1 / FS)
    env = envelope(0.3 * np.sin(2 * np.pi * 97.3 * t), FS, method="rms")
    _, h = signal.sosfreqz(design(FS).bandpass, worN=[97.3], fs=FS)
    assert np.allclose(env[500:], 0.3 * np.abs(h[0]) / np.sqrt(2), rtol=0.02)
    with pytest.raises(ValueError):
        design(FS, method="median")


def test_rms_bursts_match_visible_contractions(raw):
    onsets, _ = _bursts(envelope(raw, FS, method="rms", rms_window_s=0.25))
    assert len(onsets) == 9
    assert max(abs(a - b) for a, b in zip(onsets, VISIBLE_ONSETS)) < 0.6


def test_normalise_and_mvc(raw):
    x = np.stack([raw, 2.0 * raw])
    mvc = mvc_from_trial(x, FS)
    assert mvc.shape == (2,) and abs(mvc[1] / mvc[0] - 2.0) < 1e-9
    u = normalise(envelope(x, FS), mvc)
    assert u.min() >= 0 and u.max() == 1.0
    assert np.allclose(u[0], u[1])
    assert mvc_from_trial(raw, FS).shape == ()
    with pytest.raises(ValueError):
        normalise(u, [1.0, 0.0])


def test_activation_limits_monotone_and_closed_form():
    u = np.linspace(0, 1, 201)
    for A in (-3.0, -1.0, -0.3, -1e-3, -1e-7, 0.0):
        a = activation(u, A)
        assert a[0] == 0.0 and abs(a[-1] - 1.0) < 1e-14
        assert np.all(np.diff(a) > 0)
    assert abs(activation(0.5, -3.0) - (np.exp(-1.5) - 1) / (np.exp(-3.0) - 1)) < 1e-15
    assert np.allclose(activation(u, 0.0), u, atol=0)
    # A -> 0-: the series branch (|A| < 1e-5) and the expm1 branch agree across the switch,
    # and both approach the linear law
    assert np.max(np.abs(activation(u, -0.99e-5) - activation(u, -1.01e-5))) < 1e-7
    assert np.max(np.abs(activation(u, -1e-9) - u)) < 1e-9
    # A < 0 bends the curve above the diagonal (concave)
    assert np.all(activation(u[1:-1], -2.0) > u[1:-1])
    with pytest.raises(ValueError):
        activation(u, 0.5)
    with pytest.raises(ValueError):
        activation(u, -3.5)


def test_burst_detection_on_a_synthetic_envelope():
    """Known bursts in a noisy envelope: found at the threshold crossings; a short spike and a burst still
    open at the end are not bursts; the hysteresis keeps noise at a threshold from splitting a burst."""
    t = np.arange(0, 10.0, 1 / FS)
    env = 0.02 + 0.001 * np.random.default_rng(3).standard_normal(t.size)
    for t0, t1 in ((1.0, 2.0), (4.0, 4.05), (6.0, 7.5), (9.5, 10.0)):  # the 50 ms spike and the open end go
        env[(t >= t0) & (t < t1)] += 1.0
    env[(t >= 6.7) & (t < 6.8)] -= 0.85  # a dip to 0.17: between the thresholds, the burst holds
    found = detect_bursts(env, FS)
    assert np.allclose(found.onsets, [1.0, 6.0], atol=2 / FS) and np.allclose(found.ends, [2.0, 7.5], atol=2 / FS)
    with pytest.raises(ValueError):
        detect_bursts(env, FS, on_fraction=0.1, off_fraction=0.2)


@pytest.mark.parametrize("channels", [1, 2, 8])
def test_block_filters_equal_scipy(raw, channels):
    """The per-block band-pass/low-pass and moving-RMS calls of the envelope equal scipy's sosfilt and lfilter
    (the independent reference) to round-off, state carried over blocks, on the real recording."""
    from controllers.emg.pipeline import fir_block, sosfilt_block

    x = np.stack([np.roll(raw[:2000], 37 * c) for c in range(channels)])
    sos = signal.butter(2, [25.0, 450.0], btype="bandpass", fs=1000.0, output="sos")
    taps = np.full(100, 1.0 / 100)
    zi = signal.sosfilt_zi(sos)[:, None, :] * x[None, :, 0, None]
    zr = np.zeros((channels, len(taps) - 1))
    ref_zi, ref_zr, before = zi.copy(), zr.copy(), x.copy()
    for start in range(0, x.shape[1], 20):
        block = x[:, start:start + 20]
        y, zi = sosfilt_block(sos, block, zi)
        ref_y, ref_zi = signal.sosfilt(sos, block, axis=-1, zi=ref_zi)
        np.testing.assert_allclose(y, ref_y, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(zi, ref_zi, rtol=1e-12, atol=1e-12)
        m, zr = fir_block(taps, block * block, zr)
        ref_m, ref_zr = signal.lfilter(taps, [1.0], block * block, axis=-1, zi=ref_zr)
        np.testing.assert_allclose(m, ref_m, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(zr, ref_zr, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(x, before)  # the blocks (views of x) are never filtered in place
