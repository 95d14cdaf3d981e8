"""Sampling a recorded signal at any playback time: exact at the recorded instants, linear in between.

A :class:`Track` is the recording's times from 0 (s) and its values, one row per sample. ``sample(track,
tau, loop)`` gives the values at playback time ``tau`` (s since the first sample) and where ``tau`` falls:

- ``"before"`` (tau < 0): the first sample, held;
- ``"playing"``: the recorded sample when tau is within ``EPS`` of a recorded instant, otherwise the linear
  interpolation of its two neighbours (this is how a recording at one rate plays at the node's rate);
- ``"ended"`` (tau past the last sample, without ``loop``): the last sample, held.

With ``loop`` the track repeats with the period ``duration + last interval``: the last sample is followed,
one recorded interval later, by the first, and the interpolation between them closes the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EPS = 1e-9  # s: a device time (tick count / rate) and a CSV time (decimal text) of one instant differ by ~1e-15


@dataclass(frozen=True)
class Track:
    t: np.ndarray  # (n,) s, t[0] = 0, strictly increasing
    values: np.ndarray  # (n, m), one row per sample
    period: float  # s, the loop period

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def make_track(t: np.ndarray, values: np.ndarray) -> Track:
    """A track from times ``t`` (n,) s (any origin, strictly increasing, n ≥ 2) and ``values`` (n, m)."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if t.ndim != 1 or len(t) < 2 or values.shape[0] != len(t) or values.ndim != 2:
        raise ValueError(f"need times (n,) with n >= 2 and values (n, m), got {t.shape} and {values.shape}")
    if (np.diff(t) <= 0).any():
        raise ValueError("track times must increase strictly")
    rel = t - t[0]
    return Track(t=rel, values=values, period=float(rel[-1] + (rel[-1] - rel[-2])))


def sample(track: Track, tau: float, loop: bool = False) -> tuple[np.ndarray, str]:
    """The values (m,) at playback time ``tau`` s and the phase: "before", "playing" or "ended"."""
    if tau < -EPS:
        return track.values[0], "before"
    tau = max(tau, 0.0)
    if loop:
        tau = tau % track.period
        if track.period - tau <= EPS:  # the start of the next loop
            return track.values[0], "playing"
    elif tau > track.duration + EPS:
        return track.values[-1], "ended"
    i = int(np.searchsorted(track.t, tau + EPS, side="right")) - 1
    if tau - track.t[i] <= EPS:
        return track.values[i], "playing"
    if i + 1 < len(track.t):
        t_next, v_next = track.t[i + 1], track.values[i + 1]
    else:  # only when looping: the closing interval, last sample → first
        t_next, v_next = track.period, track.values[0]
    w = (tau - track.t[i]) / (t_next - track.t[i])
    return track.values[i] + w * (v_next - track.values[i]), "playing"
