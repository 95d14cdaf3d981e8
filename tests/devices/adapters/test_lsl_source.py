"""``LslEmgSource`` over a stand-in inlet (real ``pylsl.StreamInfo``, no network) and composed into a node."""

from __future__ import annotations

import numpy as np
import pylsl
import pytest

from devices.adapters.compose import WithEmg
from devices.adapters.lsl.source import LslEmgSource, LslError, channel_entries, mv_per, resolve
from devices.adapters.still import StillArm
from devices.node import DeviceNode
from devices.node.mock import MockDevice


def stream_info(channels=2, rate=1000.0, labels=None, units=None, name="amp"):
    info = pylsl.StreamInfo(name, "EMG", channels, rate, "float32", f"{name}-id")
    if labels or units:
        entries = info.desc().append_child("channels")
        for i in range(channels):
            channel = entries.append_child("channel")
            if labels:
                channel.append_child_value("label", labels[i])
            if units:
                channel.append_child_value("unit", units[i])
    return info


class FakeInlet:
    """Chunks queued by the test come out of ``pull_chunk`` like a pylsl inlet's (as_numpy)."""

    def __init__(self, info):
        self._info = info
        self.chunks: list[tuple[np.ndarray, np.ndarray]] = []

    def info(self):
        return self._info

    def pull_chunk(self, timeout=0.0, max_samples=1024, as_numpy=True):
        if not self.chunks:
            return np.empty((0, self._info.channel_count()), dtype=np.float32), np.empty(0)
        return self.chunks.pop(0)

    def close_stream(self):
        pass


def test_channel_names_and_units_come_from_the_stream_description():
    info = stream_info(labels=["biceps", "triceps"], units=["microvolts", "µV"])
    assert channel_entries(info) == [("biceps", "microvolts"), ("triceps", "µV")]
    source = LslEmgSource(FakeInlet(info), clock=lambda: 0.0)
    assert source.channels == ["biceps", "triceps"] and source.units == ["microvolts", "µV"]
    assert source.scale.tolist() == [1e-3, 1e-3] and source.rate_hz == 1000.0 and source.passthrough
    assert source.extra["lsl"]["name"] == "amp" and source.extra["lsl"]["mode"] == "passthrough"


def test_defaults_and_overrides():
    plain = LslEmgSource(FakeInlet(stream_info(channels=3)), clock=lambda: 0.0)
    assert plain.channels == ["ch0", "ch1", "ch2"] and plain.units == ["mV"] * 3  # undeclared: mV, logged
    named = LslEmgSource(FakeInlet(stream_info()), channels=["a", "b"], unit="V", rate_hz=500.0, clock=lambda: 0.0)
    assert named.channels == ["a", "b"] and named.scale.tolist() == [1e3, 1e3]
    assert not named.passthrough and named.extra["lsl"]["mode"] == "resampled"


@pytest.mark.parametrize("kwargs, info, message", [
    ({"channels": ["a"]}, stream_info(), "1 channel names (a) for the 2 channels of stream 'amp'"),
    ({}, stream_info(rate=0.0), "stream 'amp' is irregular (nominal rate 0): give the rate to resample to"),
    ({}, stream_info(units=["furlongs", "mV"]), "unknown sEMG unit 'furlongs'; expected V, mV or µV "
                                                "(or give the unit explicitly)"),
    ({"rate_hz": -5.0}, stream_info(), "sEMG rate must be a positive number of Hz, got -5"),
    ({}, pylsl.StreamInfo("markers", "EMG", 1, 0.0, "string", "m"), "stream 'markers' carries text, not sEMG samples"),
])
def test_refusals(kwargs, info, message):
    with pytest.raises(LslError) as error:
        LslEmgSource(FakeInlet(info), clock=lambda: 0.0, **kwargs)
    assert str(error.value) == message


def test_units():
    assert [mv_per(u) for u in ("V", "volts", "mV", "millivolts", "uV", "µV", "μV", "microvolts")] == \
        [1e3, 1e3, 1.0, 1.0, 1e-3, 1e-3, 1e-3, 1e-3]


def test_resolve_names_what_it_looked_for():
    with pytest.raises(LslError) as error:
        resolve("EMG", "no-such-amplifier-7f3a", timeout=0.2)
    assert str(error.value).startswith("no LSL stream of type 'EMG' named 'no-such-amplifier-7f3a' found "
                                       "within 0.2 s (visible streams: ")
    with pytest.raises(LslError, match="cannot contain a quote"):
        resolve("EMG", "o'clock", timeout=0.1)


def test_composed_into_a_node_the_samples_arrive_unchanged_on_the_device_clock(bus):
    inlet = FakeInlet(stream_info(labels=["biceps", "triceps"], units=["uV", "uV"]))
    # the LSL clock reads device time + 1000 s. In real time read_emg runs just after its period's start;
    # in lockstep node.t is already the period's end when it runs, so the clock reads one period back
    node = None
    source = LslEmgSource(inlet, clock=lambda: node.t - node.control_period + 1000.0)
    node = DeviceNode(WithEmg(StillArm("emg_amplifier", "test amplifier"), source), "amp-1", rate_hz=500.0,
                      physics_rate_hz=500.0, publish=bus.publish)
    assert node.info.emg_channels == ["biceps", "triceps"] and node.info.emg_rate_hz == 1000.0
    assert node.info.extra["lsl"]["name"] == "amp" and node.emg_block == 20
    values = np.arange(2000, dtype=np.float32).reshape(1000, 2)
    for k in range(50):  # one chunk of 20 samples per 20 ms, stamped when taken, 10 ms before it is read
        node.advance(10)
        stamps = 1000.0 + node.t - 0.010 - (19 - np.arange(20)) / 1000.0
        inlet.chunks.append((values[k * 20:(k + 1) * 20], stamps))
    node.advance(10)
    blocks = bus.emg
    assert [b.seq for b in blocks] == list(range(50))
    stream = np.concatenate([np.asarray(b.samples) for b in blocks], axis=1)
    assert np.array_equal(stream, values.astype(np.float64).T * 1e-3)  # µV → mV, nothing else
    acquired = np.array([0.02 * (k + 1) - 0.010 - 0.019 for k in range(50)])  # device time of each first sample
    assert np.allclose([b.t0 for b in blocks], acquired, rtol=0, atol=1e-9)
    assert source.stats["repeated"] == source.stats["dropped"] == source.stats["reanchored"] == 0


def test_with_emg_keeps_the_wrapped_model_and_its_estop_button(bus):
    source = LslEmgSource(FakeInlet(stream_info()), clock=lambda: 0.0)
    mock = MockDevice()
    model = WithEmg(mock, source)
    node = DeviceNode(model, "mock-emg", publish=bus.publish)
    assert node.info.kind == "mock" and node.info.command_interfaces == ["motor_torque", "stiffness", "position"]
    mock.estop_input = True
    node.advance(1)
    assert node.status == "estop" and model.estop_input
