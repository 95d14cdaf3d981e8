"""The MVC calibration trial on a real biceps recording: streamed blocks give the batch routine's value."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.emg import mvc_from_trial
from controllers.runtime.calibration import MvcCalibration
from devices.protocol import DeviceInfo, EmgBlock
from tests.data import BICEPS_EMG

FS = 1000.0


def _info(channels: list[str]) -> DeviceInfo:
    return DeviceInfo(device_id="pvsed-1", kind="pvsed", dof=1, joint_names=["elbow"], joint_min=[0.0],
                      joint_max=[2.0], velocity_max=[5.0], torque_max=[10.0], rate_hz=500.0, physics_rate_hz=2000.0,
                      emg_channels=channels, emg_rate_hz=FS)


def _blocks(raw: np.ndarray, size: int):
    for seq, start in enumerate(range(0, raw.shape[1], size)):
        yield EmgBlock(device_id="pvsed-1", seq=seq, t0=start / FS, rate_hz=FS, channels=["a", "b"],
                       samples=raw[:, start:start + size].tolist())


def test_the_streamed_trial_gives_the_batch_mvc_of_the_same_samples():
    biceps = np.load(BICEPS_EMG).astype(float)
    raw = np.vstack([biceps, 0.5 * biceps])  # the pipeline is positively homogeneous: half the signal, half the MVC
    calibration = MvcCalibration("mvc-1", _info(["biceps", "triceps"]), duration_s=10.0)
    batches = [b for block in _blocks(raw, 37) if (b := calibration.on_emg(block)) is not None]
    assert calibration.done and calibration.progress == 1.0
    mvc = calibration.result()
    expected = mvc_from_trial(raw[:, :10_000], FS)  # only the trial's 10 s count
    np.testing.assert_allclose(mvc, expected, rtol=1e-12)
    assert mvc[0] == pytest.approx(2 * mvc[1], rel=1e-9)
    # the live envelope: ~50 rows a second, in mV, with the trial's own columns and seq from 0 without gaps
    rows = sum(len(b.t) for b in batches)
    assert rows == 10_000 // 20
    assert [b.seq for b in batches] == list(range(len(batches)))
    assert set(batches[0].series) == {"mvc_envelope_biceps", "mvc_envelope_triceps"}
    assert max(max(b.series["mvc_envelope_biceps"]) for b in batches) == pytest.approx(mvc[0], rel=0.2)


def test_a_silent_channel_is_refused_with_what_to_do():
    calibration = MvcCalibration("mvc-2", _info(["biceps", "triceps"]), duration_s=1.0)
    for block in _blocks(np.zeros((2, 1000)), 100):
        calibration.on_emg(block)
    with pytest.raises(ValueError, match="no activity"):
        calibration.result()


def test_a_device_without_semg_cannot_be_calibrated():
    with pytest.raises(ValueError, match="no sEMG channels"):
        MvcCalibration("mvc-3", _info([]), duration_s=1.0)
