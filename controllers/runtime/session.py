"""One therapy session's control loop, free of I/O: device messages in, command, telemetry and events out.

The runtime process (``controllers.runtime.node``) feeds it bus messages and publishes what it returns;
tests and the offline simulator drive it directly with a simulator's messages.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controllers.runtime.bindings import Binding, binding_for
from controllers.runtime.safety import Supervisor
from devices.protocol import (
    Command,
    DeviceInfo,
    DeviceState,
    EmgBlock,
    ReferenceState,
    SessionEvent,
    TelemetryBatch,
)
from devices.protocol.columns import MODE_CODES

TELEMETRY_RATE_HZ = 50.0
MODE_DWELL_S = 0.2  # a derived mode must hold this long before it is shown, recorded and announced
GAP_EVENT_EVERY_S = 1.0  # at most one states_missed event per second of device time


@dataclass
class StepResult:
    command: Command | None = None
    batch: TelemetryBatch | None = None
    events: list[SessionEvent] = field(default_factory=list)
    fault: str = ""  # non-empty: the session must fault (the command is a protective stop)


class SessionLoop:
    """Binds one controller to one device for one session.

    ``on_state`` is called once per device state (the control period is the device's ``rate_hz``);
    ``on_emg`` and ``on_reference`` update the latest sEMG activation and healthy-arm reference.
    """

    def __init__(self, session_id: str, controller: str, params: dict[str, Any], info: DeviceInfo,
                 patient: dict[str, Any], supervision: str = "remote"):
        self.session_id = session_id
        self.supervision = supervision
        self.info = info
        self.binding: Binding = binding_for(controller, info)
        self.user_params = dict(params)
        self.patient = dict(patient)
        self.params = self.binding.make_params(self.user_params, info, self.patient)
        self.state = self.binding.initial_state(self.params)
        self.conditioner = self.binding.make_conditioner(info, self.patient)
        self.supervisor = Supervisor(info, self.patient)
        self.dt = 1.0 / info.rate_hz
        self.batch_size = max(1, round(info.rate_hz / TELEMETRY_RATE_HZ))
        self.reference: ReferenceState | None = None
        self.activation = np.zeros(len(info.emg_channels))
        self.mode = ""  # the assistance mode shown and recorded (debounced, see _follow_mode)
        self._candidate, self._candidate_ticks = "", 0
        self.forced_mode = "auto"
        self.paused = False
        self._started = False  # the supervisor's slew limits start from the first state followed
        self._command_seq = 0
        self._batch_seq = 0
        self._event_seq = 0
        # the rows of the batch being filled, as the binding returned them (columns are built at flush,
        # one list comprehension per column instead of one append per column and tick)
        self._rows: list[dict[str, float]] = []
        self._modes: list[float] = []
        self._times: list[float] = []
        self.last_t = math.nan
        # device states that never arrived (the bus drops under overload rather than stall a device clock):
        # counted, announced, and visible in the record as the gap in t
        self.states_missed = 0
        self._last_state_seq = -1
        self._gap_reported = 0
        self._gap_event_t = -math.inf

    # --- inputs ------------------------------------------------------------------------------------

    def on_emg(self, block: EmgBlock) -> None:
        if block.samples and block.samples[0]:
            self.activation = self.conditioner.step(np.asarray(block.samples, dtype=float))

    def on_reference(self, reference: ReferenceState) -> None:
        self.reference = reference

    def on_state(self, state: DeviceState) -> StepResult:
        result = StepResult()
        self.last_t = state.t
        if self._last_state_seq >= 0 and state.seq > self._last_state_seq + 1:
            self.states_missed += state.seq - self._last_state_seq - 1
        self._last_state_seq = max(self._last_state_seq, state.seq)
        if self.states_missed > self._gap_reported and state.t - self._gap_event_t >= GAP_EVENT_EVERY_S:
            new = self.states_missed - self._gap_reported
            self._gap_reported, self._gap_event_t = self.states_missed, state.t
            result.events.append(self.event(
                "states_missed", f"{new} device state(s) did not reach the runtime ({self.states_missed} in this "
                f"session): those control periods are missing from the record", {"missed": self.states_missed}))
        if state.status in ("protective_stop", "estop"):
            result.fault = f"device reported {state.status}: {state.reason or 'no reason given'}"
            return result
        # the device (active: it counts this activation's commands only) applied a command never sent from here
        if state.status == "active" and state.last_command_seq >= self._command_seq:
            return self._safety_stop(result, state, (
                f"device {self.info.device_id} applied command {state.last_command_seq}, which this session never "
                f"sent: another publisher is writing to its command key; protective stop"))
        if not self._started:
            self.supervisor.start_from(state)
            self._started = True
        if self.paused or self.reference is None:  # nothing to follow yet: hold (and feed the watchdog)
            hold = self.supervisor.held(self.binding.hold_command(self.params, state))
            result.command = self._command_from(state.seq, hold, stop=False)
            return result
        outputs, self.state = self.binding.step(self.params, self.state, state, self.reference, self.activation, self.dt)
        setpoints, problem = self.supervisor.check(outputs.setpoints, outputs.row, state)
        if problem:
            return self._safety_stop(result, state, problem, {"row": _jsonable(outputs.row)})
        result.command = self._command_from(state.seq, setpoints, stop=False)
        changed = self._follow_mode(outputs.mode)
        if changed:
            previous, self.mode = self.mode, outputs.mode
            if previous:
                result.events.append(self.event("mode_changed", f"mode {previous} → {self.mode}",
                                                {"from": previous, "to": self.mode}))
        self._times.append(state.t)
        self._rows.append(outputs.row)
        self._modes.append(float(MODE_CODES.get(self.mode, math.nan)))
        if len(self._times) >= self.batch_size:
            result.batch = self.flush()
        return result

    def _safety_stop(self, result: StepResult, state: DeviceState, problem: str,
                     data: dict[str, Any] | None = None) -> StepResult:
        """The session faults: the hold set-points with the protective-stop flag, and a safety_stop event."""
        result.fault = problem
        result.command = self._command_from(state.seq, self.binding.hold_command(self.params, state), stop=True)
        result.events.append(self.event("safety_stop", problem, data))
        return result

    def _follow_mode(self, candidate: str) -> bool:
        """True when ``candidate`` becomes the shown mode: at once when none is shown yet or the mode is
        forced, otherwise once it has held for MODE_DWELL_S (TPI hovering at a threshold would flip it
        every few milliseconds: noise for the clinician, a storm of events for the record)."""
        if candidate == self.mode:
            self._candidate, self._candidate_ticks = candidate, 0
            return False
        if not self.mode or self.forced_mode != "auto":
            return True
        if candidate != self._candidate:
            self._candidate, self._candidate_ticks = candidate, 0
        self._candidate_ticks += 1
        return self._candidate_ticks * self.dt >= MODE_DWELL_S

    # --- therapist requests ------------------------------------------------------------------------

    def set_params(self, changes: dict[str, Any]) -> SessionEvent:
        """Validate and apply parameter changes; raises the registry's ParameterError when refused."""
        merged = {**self.user_params, **changes}
        params = self.binding.make_params(merged, self.info, self.patient)
        before = {name: self.user_params.get(name) for name in changes}
        self.params = self.binding.carry_forced_mode(self.params, params)
        self.user_params = merged
        return self.event("params_changed", "parameters changed: " + ", ".join(f"{k} = {v}" for k, v in changes.items()),
                          {"before": before, "after": dict(changes)})

    def set_mode(self, mode: str) -> SessionEvent:
        self.params = self.binding.force_mode(self.params, mode)
        previous, self.forced_mode = self.forced_mode, mode
        return self.event("forced_mode", f"assistance mode set to {mode} (was {previous})",
                          {"from": previous, "to": mode})

    # --- outputs -----------------------------------------------------------------------------------

    def flush(self) -> TelemetryBatch | None:
        if not self._times:
            return None
        nan, rows = math.nan, self._rows
        series = {name: self._modes if name == "mode" else [float(row.get(name, nan)) for row in rows]
                  for name in self.binding.column_names}
        batch = TelemetryBatch(session_id=self.session_id, seq=self._batch_seq, t=self._times, series=series)
        self._batch_seq += 1
        self._times, self._rows, self._modes = [], [], []
        return batch

    @property
    def telemetry_seq(self) -> int:
        return self._batch_seq - 1

    def event(self, kind: str, message: str, data: dict[str, Any] | None = None) -> SessionEvent:
        event = SessionEvent(session_id=self.session_id, seq=self._event_seq, t=self.last_t, wall_time=time.time(),
                             kind=kind, message=message, data=data or {})
        self._event_seq += 1
        return event

    def stop_command(self, state_seq: int) -> Command:
        """The last command of a session: compliant, and ask the device for its protective stop."""
        return self._command_from(state_seq, self.binding.compliant_setpoints(self.info), stop=False)

    def _command_from(self, state_seq: int, setpoints: dict[str, list[float]], stop: bool) -> Command:
        command = Command(device_id=self.info.device_id, seq=self._command_seq, state_seq=state_seq,
                          protective_stop=stop, session_id=self.session_id, **setpoints)
        self._command_seq += 1
        return command


def _jsonable(row: dict[str, float]) -> dict[str, float | None]:
    return {name: (value if math.isfinite(value) else None) for name, value in row.items()}
