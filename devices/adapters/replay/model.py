"""The replay device model: a recording played back as a live 1-DOF device by the ordinary DeviceNode.

Sources (see ``devices.adapters.replay.files`` for the formats): a recorded session (CSV: joint state,
stiffness, interaction, the healthy arm's reference), raw sEMG (.npy), or both. Without a CSV the joint
state is a still elbow (``devices.adapters.still``).

Playback time. ``start="activate"`` (the default): the device holds the first sample (velocities 0, sEMG
silent = 0 mV) until it is activated, and every activation restarts the recording, so that the first
state of a session is the recording's first sample. ``start="launch"``: the recording plays from device
time 0. Deactivation and stops do not pause it: a recording cannot be held back. At the end (no ``loop``)
the device stays at the last sample with velocities 0 and the sEMG falls silent (0 mV); with ``loop`` each
stream repeats on its own length (give a CSV and an .npy of one length to keep them aligned).

Every command is ignored (``step`` drives nothing): it is a recording. The DeviceInfo says so in its
description, has no command interface and a torque limit of 0 N·m; the node's lifecycle, watchdog, info
query, liveliness and E-stop work as on any device.

Rates. States are sampled at the node's rate: exactly the recorded rows where the node's instants fall on
them, linear interpolation in between (``track.sample``). sEMG is published at the file's own rate in the
node's blocks; its samples are the file's, unchanged.

``on_event(event, t)`` is called with "playing", "looped" and "ended" (t = device time, s);
:func:`follow_playback` turns these into log lines and the ``playback`` field of the info query's ``extra``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import msgspec
import numpy as np

from devices.adapters.replay.files import EmgRecording, Recording
from devices.adapters.replay.track import EPS, make_track, sample
from devices.adapters.still import JOINT_MAX, JOINT_MIN, STILL_ANGLE, VELOCITY_MAX
from devices.node.model import Actuation, DeviceModel, Measurement, ModelDescription

log = logging.getLogger("devices.adapters.replay")

STARTS = ("activate", "launch")
SPEED_MARGIN = 1.5  # velocity_max ≥ this × the fastest recorded joint speed: a replay never trips over-speed
# track layout: (name in the CSV, derivative appended after it?)
_LAYOUT = (("theta", True), ("theta_motor", True), ("stiffness", False), ("interaction", False), ("theta_ref", True))


class ReplayModel(DeviceModel):
    def __init__(self, recording: Recording | None = None, emg: EmgRecording | None = None, *, loop: bool = False,
                 start: str = "activate", kind: str = "replay", still_angle: float = STILL_ANGLE,
                 on_event: Callable[[str, float], None] | None = None):
        if recording is None and emg is None:
            raise ValueError("nothing to replay: give a recording CSV, an sEMG .npy or both")
        if start not in STARTS:
            raise ValueError(f"unknown start {start!r}; expected one of {', '.join(STARTS)}")
        if recording is None and not JOINT_MIN <= still_angle <= JOINT_MAX:
            raise ValueError(f"still angle {still_angle:g} rad is outside the elbow range "
                             f"{JOINT_MIN:g} … {JOINT_MAX:.4f} rad")
        self.recording, self.emg, self.loop, self.start, self.kind = recording, emg, loop, start, kind
        self.still_angle = float(still_angle)
        self.on_event = on_event
        self.track = None
        self.index: dict[str, int] = {}  # column name (derivatives: name + "_d") → track column
        if recording is not None:
            columns: list[np.ndarray] = []
            for name, derive in _LAYOUT:
                if name in recording.columns:
                    values = recording.columns[name]
                    self.index[name] = len(columns)
                    columns.append(values)
                    if derive:
                        self.index[name + "_d"] = len(columns)
                        columns.append(np.gradient(values, recording.t))
            self.track = make_track(recording.t, np.column_stack(columns))
        self._velocities = [i for name, i in self.index.items() if name.endswith("_d")]
        self.duration = max(self.track.duration if self.track else 0.0, emg.duration_s if emg else 0.0)
        self._t = 0.0  # device time, s
        self._origin: float | None = 0.0 if start == "launch" else None  # device time of playback time 0
        self._restart = False  # activated: playback restarts at the next measurement
        self._row: np.ndarray | None = None
        self._emitted = 0  # sEMG samples published
        self.phase = "playing" if start == "launch" else "waiting"
        self.loops = 0
        self.playback = {"state": self.phase, "t": 0.0, "loops": 0}  # the last change, for the info query

    # --- DeviceModel -----------------------------------------------------------------------------------

    def describe(self) -> ModelDescription:
        joint_min, joint_max, velocity_max = JOINT_MIN, JOINT_MAX, VELOCITY_MAX
        stiffness_min: list[float] = []
        stiffness_max: list[float] = []
        replay: dict = {"loop": self.loop, "start": self.start, "duration_s": self.duration}
        parts = []
        if self.recording is not None:
            theta = self.recording.columns["theta"]
            speed = float(np.max(np.abs(self.track.values[:, self.index["theta_d"]])))
            joint_min, joint_max = min(joint_min, float(theta.min())), max(joint_max, float(theta.max()))
            velocity_max = max(velocity_max, SPEED_MARGIN * speed)
            if "stiffness" in self.recording.columns:
                stiffness_min = [float(self.recording.columns["stiffness"].min())]
                stiffness_max = [float(self.recording.columns["stiffness"].max())]
            replay.update(file=self.recording.path, samples=len(self.recording.t),
                          recording_rate_hz=self.recording.rate_hz, columns=["t", *self.recording.columns],
                          ignored_columns=list(self.recording.ignored))
            parts.append(f"recorded session {self.recording.path}")
        else:
            replay["still_angle"] = self.still_angle
            parts.append("a still elbow")
        if self.emg is not None:
            replay.update(emg_file=self.emg.path, emg_samples=int(self.emg.samples.shape[1]))
            parts.append(f"raw sEMG {self.emg.path}")
        return ModelDescription(
            kind=self.kind, dof=1, joint_names=["elbow"], joint_min=[joint_min], joint_max=[joint_max],
            velocity_max=[velocity_max], torque_max=[0.0], stiffness_min=stiffness_min, stiffness_max=stiffness_max,
            emg_channels=list(self.emg.channels) if self.emg else [],
            emg_rate_hz=self.emg.rate_hz if self.emg else 0.0, command_interfaces=[],
            description=f"replay of {' with '.join(parts)}: publishes the recording as it was and ignores every "
                        f"command (torque, stiffness, position) — it is a recording",
            extra={"replay": replay, "playback": dict(self.playback)})

    def step(self, actuation: Actuation, dt: float) -> None:
        """Advance the playback clock; the actuation is ignored (a recording cannot be driven)."""
        self._t += dt

    def on_activate(self) -> None:
        if self.start == "activate":
            self._restart = True

    def measure(self) -> Measurement:
        if self._restart:
            self._restart = False
            self._origin = self._t
            self.loops = 0
            self._set_phase("playing")
        tau = self._t - self._origin if self._origin is not None else -1.0
        self._follow(tau)
        if self.track is None:
            return Measurement(q=[self.still_angle], qd=[0.0])
        row, phase = sample(self.track, tau, self.loop)
        if phase != "playing":
            row = row.copy()
            row[self._velocities] = 0.0  # held: the joint does not move
        self._row = row
        i = self.index
        take = lambda name: [float(row[i[name]])] if name in i else []  # noqa: E731
        return Measurement(q=take("theta"), qd=take("theta_d"), motor_q=take("theta_motor"),
                           motor_qd=take("theta_motor_d"), stiffness=take("stiffness"),
                           interaction=take("interaction"))

    def reference(self) -> tuple[list[float], list[float]] | None:
        if "theta_ref" not in self.index or self._row is None:
            return None
        return [float(self._row[self.index["theta_ref"]])], [float(self._row[self.index["theta_ref_d"]])]

    def read_emg(self, block: int) -> list[tuple[float, np.ndarray]]:
        if self.emg is None:
            return []
        rate = self.emg.rate_hz
        n_blocks = (int(math.floor(self._t * rate + 1e-6)) - self._emitted) // block
        if n_blocks <= 0:
            return []
        n = self._emitted + np.arange(n_blocks * block)
        samples = np.zeros((self.emg.samples.shape[0], len(n)))
        if self._origin is not None and not self._restart:
            k = n - int(round(self._origin * rate))
            length = self.emg.samples.shape[1]
            if self.loop:
                k = np.where(k >= 0, k % length, -1)
            valid = (k >= 0) & (k < length)
            samples[:, valid] = self.emg.samples[:, k[valid]]
        start = self._emitted
        self._emitted += len(n)
        return [((start + b * block) / rate, samples[:, b * block:(b + 1) * block]) for b in range(n_blocks)]

    # --- playback phase --------------------------------------------------------------------------------

    def _follow(self, tau: float) -> None:
        if tau < 0:
            return
        if self.loop:
            period = self.track.period if self.track is not None else self.emg.duration_s
            loops = int(math.floor(tau / period + EPS))
            if loops > self.loops:
                self.loops = loops
                self._notify("looped")
        elif self.phase == "playing" and tau > self.duration + EPS:
            self._set_phase("ended")

    def _set_phase(self, phase: str) -> None:
        self.phase = phase
        self._notify(phase)

    def _notify(self, event: str) -> None:
        self.playback = {"state": self.phase, "t": self._t, "loops": self.loops}
        if self.on_event is not None:
            self.on_event(event, self._t)


def follow_playback(node, model: ReplayModel) -> None:
    """Log the model's playback events and keep ``node.info.extra["playback"]`` current (state, device
    time of the change, loops), so the info query tells whether the recording is still playing."""

    def on_event(event: str, t: float) -> None:
        if event == "ended":
            log.info("device %s: replay ended at t=%.3f s; holding the last sample", node.device_id, t)
        elif event == "looped":
            log.info("device %s: replay loop %d begins at t=%.3f s", node.device_id, model.loops, t)
        else:
            log.info("device %s: replay playing from t=%.3f s", node.device_id, t)
        extra = {**node.info.extra, "playback": dict(model.playback)}
        node.info = msgspec.structs.replace(node.info, extra=extra)  # one attribute swap: safe across threads

    model.on_event = on_event
