"""The device node: lifecycle, watchdog and publication around any :class:`DeviceModel`.

Transport-free: the node publishes through a ``publish(key, payload_bytes)`` callable and is fed through
``on_command(payload)``, ``handle_control(payload) -> bytes`` and ``handle_info(payload) -> bytes``;
``devices.node.transport`` wires these to Zenoh, tests call them directly. In one process (the offline
simulator) ``deliver(key, message)`` takes the messages themselves instead of their encoding, and
``accept_command(command)`` takes a Command object: the same checks, without a codec round trip that
would give back an equal message. The clock is not inside either:
``tick()`` runs one control period, ``advance(n)`` runs n of them back to back (lockstep, for tests), and
``devices.node.runner`` paces ``tick()`` in real time.

One control period (``tick``), at device time t = k / rate_hz:
1. take the newest command that arrived since the last tick (older ones in between are superseded);
   while active a command with a new seq is applied and resets the watchdog, otherwise the watchdog counts
   a missed period; ``watchdog_periods`` missed in a row → protective stop (latched);
2. publish DeviceState (seq k, t) and ReferenceState, sampled at t, with the status just decided;
3. run ``physics_rate_hz / rate_hz`` physics ticks with the actuation (re-read each tick, so an E-stop
   from the control query acts within one physics tick of the next period);
4. publish every complete EmgBlock.

Commands are held until a newer one arrives; an empty field means "not commanded" and gets the safe value
(zero torque, minimum stiffness, no position). Set-points beyond the described limits are saturated at
the actuator and counted (``stats["saturated"]``). Commands are only applied while active; a command's
``protective_stop`` flag is honoured while active. A command with a seq not above the last applied one
is stale (counted, not applied, does not feed the watchdog); after ``activate`` any seq is accepted again.

Command timing (``self.timing``, ``devices.node.timing``): each state published while active is stamped
(``time.perf_counter``), the first command answering it stamped on arrival, and at the next tick's intake
the node decides whether the command it applies answers the previous state (on time) or not (late).

``missed_periods`` in the state counts control periods since the later of the last applied command and the
last activation (in every status); ``last_command_seq`` is -1 until a command was applied.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from devices.protocol import keys
from devices.protocol.codec import DropCounter, encode
from devices.protocol.messages import (
    Command,
    DeviceControlReply,
    DeviceControlRequest,
    DeviceInfo,
    DeviceState,
    EmgBlock,
    InfoRequest,
    ReferenceState,
    all_finite,
)
from devices.node.lifecycle import transition
from devices.node.model import Actuation, DeviceModel
from devices.node.timing import CommandTiming

log = logging.getLogger("devices.node")

StatusListener = Callable[[str, str, str], None]  # (old status, new status, reason)


class _ConfigJob:
    """A configure request handed from a query thread to the tick thread."""

    def __init__(self, config: dict[str, Any]):
        self.config = config
        self.done = threading.Event()
        self.reply: DeviceControlReply | None = None


class DeviceNode:
    """Runs one device model on the bus contract. Thread-safe between the loop and the bus callbacks."""

    def __init__(self, model: DeviceModel, device_id: str, *, rate_hz: float = 500.0,
                 physics_rate_hz: float = 1000.0, watchdog_periods: int = 20, emg_block_s: float = 0.02,
                 publish: Callable[[str, bytes], None] | None = None,
                 deliver: Callable[[str, Any], None] | None = None):
        keys.check_id(device_id)
        if rate_hz <= 0 or physics_rate_hz <= 0:
            raise ValueError("rates must be positive")
        decimation = physics_rate_hz / rate_hz
        if abs(decimation - round(decimation)) > 1e-9 or round(decimation) < 1:
            raise ValueError(f"physics rate {physics_rate_hz} Hz must be an integer multiple of the control "
                             f"rate {rate_hz} Hz")
        if watchdog_periods < 1:
            raise ValueError("watchdog_periods must be at least 1")
        self.model = model
        self.device_id = device_id
        self.rate_hz = float(rate_hz)
        self.physics_rate_hz = float(physics_rate_hz)
        self.decimation = int(round(decimation))
        self.watchdog_periods = int(watchdog_periods)
        self.dt = 1.0 / self.physics_rate_hz
        self.control_period = 1.0 / self.rate_hz
        self._publish = publish or (lambda key, payload: None)
        self._deliver = deliver  # set: messages go out as objects, not encoded (one process, no bus)

        self.device_id = device_id
        d = model.describe()
        self.description = d
        self.dof = d.dof
        self.info = self._info_from(d)
        self.emg_block = max(1, int(round(emg_block_s * d.emg_rate_hz))) if d.emg_channels else 0

        self.key_state = keys.device_state(device_id)
        self.key_reference = keys.device_reference(device_id)
        self.key_emg = keys.device_emg(device_id)
        self.key_command = keys.device_command(device_id)
        self.key_control = keys.device_control(device_id)
        self.key_info = keys.device_info(device_id)

        self.drops = DropCounter(f"device {device_id} command")
        self.control_drops = DropCounter(f"device {device_id} control")
        self.stats: Counter[str] = Counter()
        self.listeners: list[StatusListener] = []
        self.timing = CommandTiming()

        self._lock = threading.Lock()
        self._status = "inactive"
        self._reason = ""
        self._pending: Command | None = None
        self._held: Command | None = None
        self._actuation = Actuation.safe(self.dof, self._stiffness_floor())
        self._safe = self._actuation
        self._last_seq = -1
        self._accept_any = True
        self._session_id = ""  # the session the device was activated for ("": any); commands of others dropped
        self._missed = 0
        self._counting = False  # missed periods are counted once a command was applied or after activation
        self._tick = 0  # physics ticks since start
        self._seq = 0  # state seq
        self._emg_seq = 0
        self._activated = False  # set by `activate`, consumed by the next tick (model.on_activate)
        self._config_job: _ConfigJob | None = None  # a configure waiting for the tick thread
        self.serving = False  # True while a real-time loop ticks this node from its own thread

    # --- public read-only view ------------------------------------------------------------------------

    @property
    def status(self) -> str:
        return self._status

    @property
    def reason(self) -> str:
        return self._reason

    @property
    def t(self) -> float:
        """Device clock (s) = physics ticks / physics rate."""
        return self._tick / self.physics_rate_hz

    @property
    def seq(self) -> int:
        """Seq of the next state to publish."""
        return self._seq

    @property
    def last_command_seq(self) -> int:
        return self._last_seq

    @property
    def missed_periods(self) -> int:
        return self._missed

    def set_publisher(self, publish: Callable[[str, bytes], None]) -> None:
        self._publish = publish

    # --- bus inputs (called from transport threads) ---------------------------------------------------

    def on_command(self, payload) -> None:
        """A payload received on the command key: decoded, validated, kept as the newest command."""
        arrived = time.perf_counter()
        command = self.drops.decode(self.key_command, payload, Command)
        if command is not None:
            self._take_command(command, arrived)

    def accept_command(self, command: Command) -> None:
        """A Command object from this process (no bus between): the checks of ``on_command`` after decoding."""
        self._take_command(command, time.perf_counter())

    def _take_command(self, command: Command, arrived: float) -> None:
        if command.device_id != self.device_id:
            self.drops.record("wrong_device", f"command for {command.device_id!r} on {self.key_command}")
            return
        for name in ("motor_torque", "stiffness", "position"):
            values = getattr(command, name)
            if values and len(values) != self.dof:
                self.drops.record("wrong_dof", f"{name} has {len(values)} values for {self.dof} DOF")
                return
        if self._session_id and command.session_id != self._session_id and not command.protective_stop:
            self.drops.record("wrong_session", f"command of session {command.session_id!r}; the device is "
                                               f"active for {self._session_id!r}")
            return
        self.timing.arrived(command.state_seq, arrived)
        with self._lock:
            self.stats["received"] += 1
            if self._pending is not None and self._pending.protective_stop and not command.protective_stop:
                self.stats["after_stop_request"] += 1  # a stop request waiting for the tick is never overwritten
                return
            if not command.protective_stop and ((not self._accept_any and command.seq <= self._last_seq) or (
                    self._pending is not None and command.seq <= self._pending.seq)):
                self.stats["stale"] += 1  # an old command never displaces a newer one waiting for the tick
                return
            self._pending = command

    def control(self, op: str, reason: str = "", session_id: str = "") -> DeviceControlReply:
        """Apply a lifecycle op (activate, deactivate, reset, estop, protective_stop) and answer it.
        ``activate`` with a ``session_id`` binds the device to that session until the next activation:
        commands of any other session are dropped (counted as ``wrong_session``)."""
        if op == "configure":
            return self.configure({})
        with self._lock:
            before = self._status
            step = transition(before, op)
            if step.ok and op == "reset" and self.model.estop_input:
                step = step._replace(status=before, ok=False, error="the E-stop button is still pressed; release it first")
            if step.ok:
                if op == "activate" and before != "active":
                    self._set_status_locked("active", "")
                    self._missed = 0
                    self._counting = True
                    self._accept_any = True
                    self._last_seq = -1  # last_command_seq reports this activation's commands only
                    self._session_id = session_id
                    self._held = None
                    self._actuation = self._safe
                    self._activated = True
                    self.timing.armed = False  # counting resumes with the first command of this activation
                elif op == "estop":
                    self._set_status_locked("estop", f"estop: {reason or 'requested'}")
                elif op == "protective_stop" and step.status == "protective_stop" and before != "protective_stop":
                    self._set_status_locked("protective_stop", f"protective stop requested: {reason or 'no reason given'}")
                elif op in ("deactivate", "reset") and step.status != before:
                    self._set_status_locked(step.status, "")
            reply = DeviceControlReply(ok=step.ok, op=op, status=self._status, error=step.error)
        if not step.ok:
            log.warning("device %s: %s refused: %s", self.device_id, op, step.error)
        return reply

    def _info_from(self, d) -> DeviceInfo:
        return DeviceInfo(
            device_id=self.device_id, kind=d.kind, dof=d.dof, joint_names=list(d.joint_names),
            rate_hz=self.rate_hz, physics_rate_hz=self.physics_rate_hz, watchdog_periods=self.watchdog_periods,
            joint_min=list(d.joint_min), joint_max=list(d.joint_max), velocity_max=list(d.velocity_max),
            torque_max=list(d.torque_max), stiffness_min=list(d.stiffness_min), stiffness_max=list(d.stiffness_max),
            emg_channels=list(d.emg_channels), emg_rate_hz=float(d.emg_rate_hz),
            command_interfaces=list(d.command_interfaces), model=dict(d.model), description=d.description,
            extra=dict(d.extra), streams=self._streams(d))

    def _streams(self, d) -> list[str]:
        """What this node publishes: states always, the reference arm when the model has one, sEMG when
        it lists channels."""
        streams = ["state"]
        if self.model.reference() is not None:
            streams.append("reference")
        if d.emg_channels:
            streams.append("emg")
        return streams

    def configure(self, config: dict[str, Any], timeout_s: float = 2.0) -> DeviceControlReply:
        """Apply the model's options while inactive. While ``serve`` runs the node (``self.serving``) the
        tick thread applies them before its next tick — the model is never changed under a running tick."""
        with self._lock:
            step = transition(self._status, "configure")
            if not step.ok:
                return DeviceControlReply(ok=False, op="configure", status=self._status, error=step.error)
            if self.serving:
                job = _ConfigJob(dict(config))
                self._config_job = job
        if not self.serving:
            return self._apply_config(dict(config))
        if not job.done.wait(timeout_s):
            return DeviceControlReply(ok=False, op="configure", status=self._status,
                                      error=f"the device loop did not apply the configuration within {timeout_s:g} s")
        return job.reply

    def _apply_config(self, config: dict[str, Any]) -> DeviceControlReply:
        with self._lock:
            if self._status != "inactive":
                return DeviceControlReply(ok=False, op="configure", status=self._status,
                                          error=f"configure is accepted only while inactive (device is {self._status})")
        try:
            self.model.configure(config)
        except (ValueError, TypeError) as exc:
            return DeviceControlReply(ok=False, op="configure", status=self._status, error=str(exc))
        d = self.model.describe()
        if (d.kind, d.dof, list(d.emg_channels), d.emg_rate_hz) != (self.description.kind, self.dof,
                                                                   list(self.description.emg_channels),
                                                                   self.description.emg_rate_hz):
            self._fault("configure changed the device's kind, DOF or sEMG channels; restart the node instead")
            return DeviceControlReply(ok=False, op="configure", status=self._status,
                                      error="a configuration may not change the kind, DOF or sEMG channels")
        self.description = d
        self.info = self._info_from(d)
        self.stats["configured"] += 1
        log.info("device %s configured: %s", self.device_id, config)
        return DeviceControlReply(ok=True, op="configure", status=self._status)

    def handle_control(self, payload) -> bytes:
        """Answer a device_control query payload with an encoded DeviceControlReply."""
        request = self.control_drops.decode(self.key_control, payload, DeviceControlRequest)
        if request is None:
            reply = DeviceControlReply(ok=False, op="", status=self._status,
                                       error="malformed device_control request (expected DeviceControlRequest)")
        elif request.op == "configure":
            reply = self.configure(request.config)
        else:
            reply = self.control(request.op, request.reason, request.session_id)
        return encode(reply)

    def handle_info(self, payload=None) -> bytes:
        """Answer an info query (payload: InfoRequest or empty) with the encoded DeviceInfo."""
        if payload is not None:
            data = payload.to_bytes() if hasattr(payload, "to_bytes") else bytes(payload)
            if data:
                self.control_drops.decode(self.key_info, data, InfoRequest)  # counted if foreign; answered anyway
        return encode(self.info)

    # --- the control period ----------------------------------------------------------------------------

    def advance(self, periods: int = 1) -> None:
        """Lockstep: run ``periods`` control periods back to back (no wall clock)."""
        for _ in range(periods):
            self.tick()

    def tick(self) -> None:
        """One control period: command intake and watchdog, publication, physics, EMG."""
        if self._config_job is not None:
            job, self._config_job = self._config_job, None
            job.reply = self._apply_config(job.config)
            job.done.set()
        with self._lock:
            if self.model.estop_input and self._status != "estop":  # the hardware button wins over everything
                self.stats["estop_input"] += 1
                self._set_status_locked("estop", "estop: the E-stop button was pressed")
            command, self._pending = self._pending, None
            applied = None  # the state_seq of the command applied this tick
            if self._status == "active":
                if command is not None and command.protective_stop:  # a stop request is never stale
                    self.stats["applied"] += 1
                    self._set_status_locked("protective_stop", f"command {command.seq} requested a protective stop")
                elif command is not None and (self._accept_any or command.seq > self._last_seq):
                    self._accept_locked(command)
                    applied = command.state_seq
                    self.timing.armed = True
                else:
                    if command is not None:
                        self.stats["stale"] += 1
                    self._missed += 1
                    if self._missed >= self.watchdog_periods:
                        self.stats["watchdog_trips"] += 1
                        self._set_status_locked(
                            "protective_stop",
                            f"watchdog: no command for {self._missed} control periods "
                            f"({self._missed * self.control_period * 1e3:.0f} ms; last command seq {self._last_seq})")
            else:
                if command is not None:
                    self.stats["ignored"] += 1
                if self._counting:
                    self._missed += 1
            if self._status == "active" and self.timing.last_published == self._seq - 1:
                self.timing.judge(applied, self._seq - 1)  # did the answer to the previous state make it?

        measurement = self.model.measure()
        if not all_finite(measurement.q, measurement.qd):
            self.stats["non_finite"] += 1
            self._fault("model produced a non-finite measurement")
        else:
            if self._status == "active":
                for i, (qd, limit) in enumerate(zip(measurement.qd, self.info.velocity_max)):
                    if abs(qd) > limit:
                        self._fault(f"over-speed: joint {self.info.joint_names[i]} at {qd:.2f} rad/s "
                                    f"(limit {limit:.2f} rad/s)")
                        break
            t = self.t
            seq = self._seq
            with self._lock:  # one consistent snapshot of the lifecycle fields
                status, reason, last_seq, missed = self._status, self._reason, self._last_seq, self._missed
            state = DeviceState(
                device_id=self.device_id, seq=seq, t=t, status=status, q=measurement.q, qd=measurement.qd,
                motor_q=measurement.motor_q, motor_qd=measurement.motor_qd, stiffness=measurement.stiffness,
                stiffness_actuator=measurement.stiffness_actuator, interaction=measurement.interaction,
                last_command_seq=last_seq, missed_periods=missed, reason=reason)
            if status == "active" and self.timing.armed:
                self.timing.published(seq)
            self._send(self.key_state, state)
            reference = self.model.reference()
            if reference is not None:
                self._send(self.key_reference, ReferenceState(device_id=self.device_id, seq=seq, t=t,
                                                              q=reference[0], qd=reference[1]))
        self._seq += 1

        if self._activated:
            self._activated = False
            self.model.on_activate()
        for _ in range(self.decimation):
            self.model.step(self._actuation if self._status == "active" else self._safe, self.dt)
            self._tick += 1

        if self.emg_block:
            for t0, samples in self.model.read_emg(self.emg_block):
                block = EmgBlock(device_id=self.device_id, seq=self._emg_seq, t0=float(t0),
                                 rate_hz=self.info.emg_rate_hz, channels=self.info.emg_channels,
                                 samples=samples.tolist())
                self._emg_seq += 1
                self._send(self.key_emg, block)

    # --- internals ---------------------------------------------------------------------------------------

    def _stiffness_floor(self) -> list[float]:
        return list(self.description.stiffness_min)

    def _accept_locked(self, command: Command) -> None:
        self._held = command
        self._last_seq = command.seq
        self._accept_any = False
        self._missed = 0
        self._counting = True
        self.stats["applied"] += 1
        if command.protective_stop:
            self._set_status_locked("protective_stop", f"command {command.seq} requested a protective stop")
            return
        self._actuation = self._make_actuation(command)

    def _make_actuation(self, command: Command) -> Actuation:
        d = self.description
        saturated = False
        torque = [0.0] * self.dof
        if command.motor_torque:
            for i, (value, limit) in enumerate(zip(command.motor_torque, d.torque_max)):
                torque[i] = min(max(value, -limit), limit)
                saturated |= torque[i] != value
        stiffness = list(d.stiffness_min)
        if command.stiffness and d.stiffness_min:
            for i, (value, lo, hi) in enumerate(zip(command.stiffness, d.stiffness_min, d.stiffness_max)):
                stiffness[i] = min(max(value, lo), hi)
                saturated |= stiffness[i] != value
        position: list[float] = []
        if command.position:
            for value, lo, hi in zip(command.position, d.joint_min, d.joint_max):
                position.append(min(max(value, lo), hi))
                saturated |= position[-1] != value
        if saturated:
            self.stats["saturated"] += 1
            if self.stats["saturated"] in (1, 100) or self.stats["saturated"] % 10000 == 0:
                log.warning("device %s: command %d saturated at the device limits (%d so far)",
                            self.device_id, command.seq, self.stats["saturated"])
        return Actuation(motor_torque=tuple(torque), stiffness=tuple(stiffness), position=tuple(position),
                         compliant=False)

    def _fault(self, reason: str) -> None:
        with self._lock:
            if self._status not in ("protective_stop", "estop"):
                self._set_status_locked("protective_stop", reason)

    def _set_status_locked(self, status: str, reason: str) -> None:
        old = self._status
        self._status = status
        self._reason = reason
        if status != "active":
            self._held = None
            self._actuation = self._safe
        if old != status:
            for listener in self.listeners:
                try:
                    listener(old, status, reason)
                except Exception:  # a listener must never stop the device
                    log.exception("status listener failed")

    def _send(self, key: str, message) -> None:
        try:
            if self._deliver is not None:
                self._deliver(key, message)
            else:
                self._publish(key, encode(message))
        except Exception as exc:  # the bus must not stop the device clock
            self.stats["publish_errors"] += 1
            if self.stats["publish_errors"] in (1, 100) or self.stats["publish_errors"] % 10000 == 0:
                log.warning("device %s: publish on %s failed (%d so far): %s", self.device_id, key,
                            self.stats["publish_errors"], exc)
