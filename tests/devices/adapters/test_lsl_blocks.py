"""Block assembly and clock mapping of the LSL inlet, as pure code: passthrough, slips, gaps, resampling."""

from __future__ import annotations

import numpy as np
import pytest

from devices.adapters.lsl.blocks import BlockAssembler, ClockOffset


def stream(n: int, rate: float, t0: float = 0.0, channels: int = 2):
    samples = np.column_stack([np.arange(n) * (c + 1.0) for c in range(channels)])
    return samples, t0 + np.arange(n) / rate


def pop_all(assembler, samples, times, chunk, block):
    out = []
    for i in range(0, len(times), chunk):
        assembler.push(samples[i:i + chunk], times[i:i + chunk])
        out += assembler.pop(block)
    return out


def joined(blocks):
    return np.concatenate([b for _, b in blocks], axis=1)


def test_passthrough_keeps_every_sample_and_is_independent_of_chunking():
    samples, times = stream(1000, 1000.0, t0=3.0005)
    one = pop_all(BlockAssembler(2, 1000.0, True), samples, times, 1000, 20)
    many = pop_all(BlockAssembler(2, 1000.0, True), samples, times, 7, 20)
    assert len(one) == len(many) == 50
    for (t_a, a), (t_b, b) in zip(one, many):
        assert t_a == t_b and np.array_equal(a, b)
    assert np.array_equal(joined(one), samples.T)
    assert [t for t, _ in one] == pytest.approx(3.0005 + 0.02 * np.arange(50), abs=1e-12)


def test_a_slow_amplifier_repeats_a_sample_and_a_fast_one_drops_one():
    for true_rate, counter in ((999.0, "repeated"), (1001.0, "dropped")):  # ±1000 ppm against the host
        samples, times = stream(20000, true_rate)
        assembler = BlockAssembler(2, 1000.0, True, max_drift_s=0.005)
        blocks = pop_all(assembler, samples, times, 50, 20)
        slips = assembler.stats[counter]
        # 20 s × 1 ms/s = 20 ms of drift; the first 5 ms are tolerated, then each slip takes back 1 ms
        assert 14 <= slips <= 16, (counter, slips)
        assert assembler.stats["reanchored"] == 0
        first = [int(b[0, 0]) for _, b in blocks]  # channel 0 holds the input index
        acquired = times[first]  # when each block's first sample was really taken
        assert np.max(np.abs(np.array([t for t, _ in blocks]) - acquired)) <= 0.005 + 1e-3


def test_a_gap_reanchors_the_block_times():
    samples, times = stream(200, 1000.0)
    times[100:] += 0.5  # 0.5 s of samples lost
    assembler = BlockAssembler(2, 1000.0, True)
    blocks = pop_all(assembler, samples, times, 200, 20)
    assert assembler.stats["reanchored"] == 1
    assert [t for t, _ in blocks][4:6] == pytest.approx([0.08, 0.6])
    assert np.array_equal(joined(blocks), samples.T)


def test_a_sudden_step_of_the_device_clock_reanchors_without_dropping_samples():
    samples, times = stream(400, 1000.0)
    times[200:] -= 0.015  # the node's clock re-anchored: device time now lags by 15 ms
    assembler = BlockAssembler(2, 1000.0, True)
    blocks = pop_all(assembler, samples, times, 20, 20)
    assert assembler.stats["reanchored"] == 1 and assembler.stats["dropped"] == assembler.stats["repeated"] == 0
    assert np.array_equal(joined(blocks), samples.T)
    assert [t for t, _ in blocks][9:11] == pytest.approx([0.18, 0.185])


def test_resampling_interpolates_on_the_device_grid_and_chunking_does_not_matter():
    rate_in = 2048.0
    times = 0.0123 + np.arange(4096) / rate_in
    samples = np.column_stack([np.sin(2 * np.pi * 7 * times), np.cos(2 * np.pi * 3 * times)])
    one = pop_all(BlockAssembler(2, 1000.0, False), samples, times, 4096, 20)
    many = pop_all(BlockAssembler(2, 1000.0, False), samples, times, 33, 20)
    assert len(one) == len(many) and len(one) > 90
    for (t_a, a), (t_b, b) in zip(one, many):
        assert t_a == pytest.approx(t_b, abs=1e-12) and np.allclose(a, b, atol=1e-12)
    t0 = np.array([t for t, _ in one])
    assert t0[0] == pytest.approx(0.013) and np.allclose(np.diff(t0), 0.02)  # grid points n / 1000 Hz
    grid = t0[0] + np.arange(len(one) * 20) / 1000.0
    assert np.allclose(joined(one)[0], np.sin(2 * np.pi * 7 * grid), atol=1e-3)


def test_resampling_restarts_its_grid_after_a_gap():
    times = np.concatenate((np.arange(100) / 500.0, 1.0 + np.arange(100) / 500.0))
    samples = np.column_stack([times, -times])
    assembler = BlockAssembler(2, 1000.0, False)
    blocks = pop_all(assembler, samples, times, 100, 20)
    assert assembler.stats["gaps"] == 1
    t0 = [t for t, _ in blocks]
    assert min(t for t in t0 if t > 0.5) == pytest.approx(1.0)  # nothing interpolated across the gap
    assert all(np.allclose(b[0], t + np.arange(20) / 1000.0) for t, b in blocks)


def test_resampling_keeps_its_input_ordered_when_the_mapping_steps_back():
    times = np.arange(60) / 500.0
    samples = np.column_stack([times, times])
    assembler = BlockAssembler(2, 1000.0, False)
    assembler.push(samples[:30], times[:30])
    assembler.push(samples[30:], times[30:] - 0.01)  # 10 ms back: overlaps what is buffered
    blocks = assembler.pop(10)
    assert assembler.stats["remapped"] > 0 and blocks
    grid = np.concatenate([t + np.arange(10) / 1000.0 for t, _ in blocks])
    assert np.all(np.diff(grid) > 0) and np.isfinite(joined(blocks)).all()


def test_clock_offset_is_the_top_of_recent_observations():
    rng = np.random.default_rng(1)
    offset = ClockOffset(window=5)
    true = 12.5
    for _ in range(200):  # each observation is short by a scheduling delay of 0 … 1 ms
        estimate = offset.observe(device_now=true, lsl_now=rng.uniform(0.0, 1e-3))
        assert true - 1e-3 <= estimate <= true
    assert estimate > true - 2e-4  # near the top: one on-time tick in the window is enough
    for delay in (8e-3, 6.2e-3, 4.4e-3, 2.6e-3):  # a tick 8 ms late, then catch-up ticks back to back
        assert offset.observe(device_now=true, lsl_now=delay) > true - 1e-3  # not 8 ms down
    for _ in range(5):  # the device clock re-anchored 50 ms back: followed within the window
        estimate = offset.observe(device_now=true - 0.05, lsl_now=0.0)
    assert estimate == true - 0.05
