"""Recorded data the tests use (see README.md)."""

from pathlib import Path

BICEPS_EMG = Path(__file__).with_name("biceps_bursts_1khz_mV.npy")  # 1000 Hz, one channel, mV
