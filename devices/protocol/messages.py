"""Typed messages of the bus contract (protocol version 1).

Each message is a frozen msgspec Struct encoded as MessagePack with a ``type`` tag and a
``protocol_version`` field. SI units throughout (s, rad, rad/s, N·m, N·m/rad, N, m); sEMG in mV.
Decoding validates types and the invariants in ``__post_init__`` (equal lengths, finite numbers where a
device would act on them), so a malformed message never reaches a control loop.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import msgspec

PROTOCOL_VERSION = 1

# Value ranges the decoder enforces (out of range → DecodeError "invalid", counted and dropped).
Seq = Annotated[int, msgspec.Meta(ge=0)]  # sequence numbers count from 0
SeqOrNone = Annotated[int, msgspec.Meta(ge=-1)]  # -1: nothing yet
Count = Annotated[int, msgspec.Meta(ge=0)]
Rate = Annotated[float, msgspec.Meta(gt=0.0)]  # Hz
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
Id = Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9_\-.]{1,64}$")]  # as devices.protocol.keys.check_id

DeviceStatus = Literal["inactive", "active", "protective_stop", "estop"]
"""inactive: powered, compliant, no commands expected; active: commands applied, watchdog armed;
protective_stop: latched by the watchdog, a fault or a runtime request (no assistive torque, minimum
stiffness) until an explicit ``reset``; estop: latched by the E-stop input until ``reset``."""

SessionState = Literal["idle", "calibrating", "running", "paused", "stopped", "faulted"]
Supervision = Literal["local", "remote"]
"""local: a therapist is at the device (its E-stop button in reach); remote: the session is steered from the
dashboard only. Decides what the runtime does when the backend leaves the bus (see docs/safety.md)."""
AssistanceMode = Literal["patient_in_charge", "cooperation", "robot_in_charge"]
ForcedMode = Literal["auto", "patient_in_charge", "cooperation", "robot_in_charge"]


def all_finite(*sequences: list[float]) -> bool:
    """True when no value of any sequence is NaN or infinite: one C loop per sequence (its sum) in the common
    case; a total that is not finite (a NaN, an inf, or finite values that overflow it) looks at each value."""
    return math.isfinite(sum(map(sum, sequences))) or all(math.isfinite(v) for values in sequences for v in values)


def _finite(**fields: list[float]) -> None:
    """ValueError naming the first field that holds a NaN or an infinity (callers ask ``all_finite`` first:
    it is the cheap check, this one names the field)."""
    for name, values in fields.items():
        if not all_finite(values):
            raise ValueError(f"{name} holds a non-finite value")


def _same_length(dof: int, **fields: list[float]) -> None:
    for name, values in fields.items():
        if len(values) != dof:
            raise ValueError(f"{name} has {len(values)} values, expected {dof}")


class Message(msgspec.Struct, frozen=True, tag_field="type", kw_only=True):
    protocol_version: int = PROTOCOL_VERSION

    def __post_init__(self) -> None:
        if self.protocol_version != PROTOCOL_VERSION:
            raise ValueError(f"protocol_version {self.protocol_version} is not supported (this node speaks {PROTOCOL_VERSION})")


# --- device → runtime -------------------------------------------------------------------------------


class DeviceInfo(Message, frozen=True, kw_only=True, tag="device_info"):
    """Answer to the ``info`` query: what the device is and the limits it enforces."""

    device_id: Id
    kind: str  # "pvsed", "end_effector", "cable_arm", "mock", or an adapter's own kind
    dof: int
    joint_names: list[str]
    rate_hz: Rate  # state publication rate = the control rate the device expects commands at
    physics_rate_hz: Rate  # internal rate (simulators) or hardware loop rate
    watchdog_periods: Annotated[int, msgspec.Meta(ge=1)] = 20  # commands missing this many control periods → protective stop
    joint_min: list[float]  # rad
    joint_max: list[float]  # rad
    velocity_max: list[NonNegative]  # rad/s
    torque_max: list[NonNegative]  # N·m, motor torque command limit (absolute)
    stiffness_min: list[NonNegative] = []  # N·m/rad, empty when the device has no variable stiffness
    stiffness_max: list[NonNegative] = []  # N·m/rad
    emg_channels: list[str] = []
    emg_rate_hz: NonNegative = 0.0  # Hz, 0 without sEMG
    command_interfaces: list[str] = []  # e.g. ["motor_torque", "stiffness"]
    streams: list[Literal["state", "reference", "emg"]] = []  # what the device publishes ([] = not said)
    model: dict[str, float] = {}  # nominal plant parameters for model-based control (SI)
    description: str = ""
    extra: dict[str, Any] = {}  # simulator facts (virtual patient, impairment), vendor data

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.dof < 1:
            raise ValueError("dof must be at least 1")
        _same_length(self.dof, joint_names=self.joint_names, joint_min=self.joint_min, joint_max=self.joint_max,
                     velocity_max=self.velocity_max, torque_max=self.torque_max)
        if self.rate_hz <= 0 or self.physics_rate_hz <= 0:
            raise ValueError("rates must be positive")


class DeviceState(Message, frozen=True, kw_only=True, tag="device_state"):
    """One device sample, published at ``rate_hz``. ``seq`` increases by one per sample."""

    device_id: Id
    seq: Seq
    t: float  # device clock, s
    status: DeviceStatus
    q: list[float]  # joint (output link) angles, rad
    qd: list[float]  # joint velocities, rad/s
    motor_q: list[float] = []  # main motor / frame angle at joint side (PVSED θ_1), rad
    motor_qd: list[float] = []  # rad/s
    stiffness: list[float] = []  # actual joint stiffness (PVSED K(θ_2)), N·m/rad
    stiffness_actuator: list[float] = []  # stiffness actuator position (PVSED θ_2), rad
    interaction: list[float] = []  # measured interaction torque (N·m) or force (N)
    last_command_seq: SeqOrNone = -1  # seq of the latest command applied, -1 before the first
    missed_periods: Count = 0  # control periods since that command arrived
    reason: str = ""  # why the device is stopped, when it is

    def __post_init__(self) -> None:
        super().__post_init__()
        _same_length(len(self.q), qd=self.qd)
        if not math.isfinite(self.t):
            raise ValueError("t is not finite")
        if not all_finite(self.q, self.qd):
            _finite(q=self.q, qd=self.qd)


class EmgBlock(Message, frozen=True, kw_only=True, tag="emg_block"):
    """A block of raw sEMG. ``samples[c][k]`` is channel c at time ``t0 + k / rate_hz`` (mV)."""

    device_id: Id
    seq: Seq  # +1 per block
    t0: float  # device clock of the first sample, s
    rate_hz: Rate
    channels: list[str]
    samples: list[list[float]]

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.samples) != len(self.channels):
            raise ValueError(f"{len(self.samples)} sample rows for {len(self.channels)} channels")
        lengths = {len(row) for row in self.samples}
        if len(lengths) > 1:
            raise ValueError("sample rows differ in length")
        if self.rate_hz <= 0:
            raise ValueError("rate_hz must be positive")


class ReferenceState(Message, frozen=True, kw_only=True, tag="reference_state"):
    """The healthy arm's sensors for bilateral (mirror) training, at the device rate."""

    device_id: Id
    seq: Seq  # the DeviceState.seq of the same control period
    t: float  # device clock, s
    q: list[float]  # rad
    qd: list[float]  # rad/s

    def __post_init__(self) -> None:
        super().__post_init__()
        _same_length(len(self.q), qd=self.qd)
        if not all_finite(self.q, self.qd):
            _finite(q=self.q, qd=self.qd)


# --- runtime → device -------------------------------------------------------------------------------


class Command(Message, frozen=True, kw_only=True, tag="command"):
    """Set-points for one control period. The device holds the latest until the next one arrives."""

    device_id: Id
    seq: SeqOrNone  # +1 per command; a device applies only a seq above the last one applied (-1: an
    # out-of-band stop request, obeyed whatever its seq)
    state_seq: SeqOrNone  # the DeviceState.seq this command answers (-1: none)
    motor_torque: list[float] = []  # N·m
    stiffness: list[NonNegative] = []  # N·m/rad set-point of a variable-stiffness actuator
    position: list[float] = []  # rad, for position-controlled devices
    protective_stop: bool = False  # ask the device to enter its protective stop now
    session_id: str = ""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not all_finite(self.motor_torque, self.stiffness, self.position):
            _finite(motor_torque=self.motor_torque, stiffness=self.stiffness, position=self.position)


class DeviceControlRequest(Message, frozen=True, kw_only=True, tag="device_control"):
    """Lifecycle query to a device node. ``configure`` sets options while inactive (the reply comes once
    they are applied; the ``info`` answer then reflects them); ``activate`` arms the watchdog; ``reset``
    leaves a latched stop."""

    op: Literal["configure", "activate", "deactivate", "reset", "estop", "protective_stop"]
    reason: str = ""
    config: dict[str, Any] = {}  # ``configure`` only (while inactive): the device's options, e.g. a
    # simulator's {"patient": "severe", "schedule": "ppc", "patient_params": {"delay_s": 0.3}}
    session_id: str = ""  # ``activate`` only: the session whose commands the device takes ("": any)


class DeviceControlReply(Message, frozen=True, kw_only=True, tag="device_control_reply"):
    ok: bool
    op: str
    status: str  # the device status after the request
    error: str = ""


class InfoRequest(Message, frozen=True, kw_only=True, tag="info_request"):
    pass


# --- backend ↔ runtime --------------------------------------------------------------------------------

RuntimeOp = Literal["start", "calibrate", "pause", "resume", "stop", "set_mode", "set_params", "estop", "reset",
                    "status"]


class RuntimeRequest(Message, frozen=True, kw_only=True, tag="runtime_request"):
    """Control query to a runtime. ``start`` carries the session, controller, parameters, patient and
    supervision; ``calibrate`` runs an MVC trial of ``duration_s`` under ``session_id`` (a calibration id)."""

    op: RuntimeOp
    session_id: str = ""
    controller: str = ""
    params: dict[str, Any] = {}
    patient: dict[str, Any] = {}  # anthropometrics and limits: mass_kg, forearm_length_m, rom_min/max (rad)
    mode: ForcedMode | None = None
    reason: str = ""
    supervision: Supervision = "remote"
    duration_s: Annotated[float, msgspec.Meta(gt=0.0, le=60.0)] = 5.0  # calibrate: the MVC trial's length


class RuntimeStatus(msgspec.Struct, frozen=True, kw_only=True):
    device_id: str
    state: SessionState
    session_id: str = ""
    controller: str = ""
    params: dict[str, Any] = {}
    forced_mode: ForcedMode = "auto"
    mode: str = ""  # the current assistance mode
    device_status: str = ""  # the device's last reported status, "" when unknown
    device_online: bool = False
    telemetry_seq: int = -1  # last telemetry batch seq published
    states_missed: Count = 0  # device states of this session that never reached the runtime (seq gaps)
    fault: str = ""
    supervision: Supervision = "remote"
    backend_online: bool = False  # a backend holds its liveliness token on the bus
    rate_limited: Count = 0  # control ticks whose stiffness or torque the supervisor slew-limited
    saturated: Count = 0  # control ticks whose set-points the supervisor saturated at the device's limits
    mvc: list[float] = []  # the last MVC calibration (per sEMG channel, mV), empty when none ran


class RuntimeReply(Message, frozen=True, kw_only=True, tag="runtime_reply"):
    """Ack (``ok``) or refusal with ``code`` (e.g. "busy", "not_running", "invalid_params",
    "device_offline", "device_stopped", "bad_request") and a human ``error``."""

    ok: bool
    op: str
    status: RuntimeStatus
    error: str = ""
    code: str = ""


# --- runtime → backend --------------------------------------------------------------------------------


class TelemetryBatch(Message, frozen=True, kw_only=True, tag="telemetry_batch"):
    """Every control tick of ~20 ms. ``seq`` counts batches of one session from 0 with no gaps; the
    columns are those of ``devices.protocol.columns`` for the controller (NaN where not defined).
    ``wall_time`` relates the device clock to wall time: the runtime's unix time when it published the batch,
    which is when it had the batch's last sample ``t[-1]``; so sample i came from the device at about
    ``wall_time - (t[-1] - t[i])`` (0: unknown, from a peer that does not set it)."""

    session_id: Id
    seq: Seq
    t: list[float]  # device clock, s
    series: dict[str, list[float]]
    wall_time: NonNegative = 0.0  # unix time, s, when the runtime published the batch (0: unknown)

    def __post_init__(self) -> None:
        super().__post_init__()
        n = len(self.t)
        for name, values in self.series.items():
            if len(values) != n:
                raise ValueError(f"series {name!r} has {len(values)} samples for {n} times")


EventKind = Literal[
    "started", "paused", "resumed", "stopped", "faulted", "mode_changed", "forced_mode", "params_changed",
    "safety_stop", "watchdog", "estop", "device_lost", "device_found", "states_missed", "info",
    "calibrating", "calibrated", "backend_lost", "backend_found",
]


class SessionEvent(Message, frozen=True, kw_only=True, tag="session_event"):
    session_id: Id
    seq: Seq  # counts events of one session from 0
    t: float  # device clock, s (NaN before the first state)
    wall_time: float  # unix time, s
    kind: EventKind
    message: str
    data: dict[str, Any] = {}


class SpoolRequest(Message, frozen=True, kw_only=True, tag="spool_request"):
    """Telemetry batches from ``from_seq`` on (at most ``max_batches``), and the session's events from
    ``from_event_seq`` on (-1: no events)."""

    session_id: Id
    from_seq: Seq = 0
    max_batches: Annotated[int, msgspec.Meta(ge=1, le=10000)] = 500
    from_event_seq: SeqOrNone = -1


class SpoolReply(Message, frozen=True, kw_only=True, tag="spool_reply"):
    session_id: str
    batches: list[TelemetryBatch]
    last_seq: int  # newest seq in the spool, -1 when empty
    error: str = ""
    events: list[SessionEvent] = []
    last_event_seq: int = -1  # newest event seq in the spool, -1 when none
