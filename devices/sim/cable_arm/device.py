"""The cable-arm simulator as a :class:`devices.node.model.DeviceModel` for the device node.

Keeps the current ``SimState`` and ``SemgState`` and advances them with the pure step functions. Two
independent random streams from one seed (``numpy.random.SeedSequence(seed).spawn(2)``): one for the
physics (the tremor phases), one for the sEMG, so that sEMG samples do not depend on how the node
interleaves ticks and blocks.

Published state: q / qd from the joint encoders (velocity estimated by the drive), motor_q / motor_qd from
the motor encoders at the joint side (their difference from q is the cable stretch: the cables' stiffness
is in ``info.model``). No stiffness actuator and no force sensor: ``stiffness``, ``stiffness_actuator`` and
``interaction`` are empty. Reference = the task's desired joint angles and velocities. sEMG = the affected
arm's four muscles, synthesised (``semg``) from the activations of every physics tick.
"""

from __future__ import annotations

import math
from dataclasses import asdict, fields, replace

import numpy as np

from devices.node.model import Actuation, DeviceModel, Measurement, ModelDescription
from devices.sim.cable_arm import plant as pl
from devices.sim.cable_arm import semg
from devices.sim.cable_arm import sensors as sn
from devices.sim.cable_arm import task as tk
from devices.sim.cable_arm import patient as pt
from devices.sim.cable_arm.anthropometry import Subject
from devices.sim.cable_arm.patient import EMG_CHANNELS
from devices.sim.cable_arm.sim import (SimOutputs, SimParams, advance, initial_state, make_params, observe,
                                      reference, start_session)
from devices.sim.kinds import SimOptions, merge_options
from devices.sim.patient import emg

_NO_TORQUE = (0.0, 0.0)
VELOCITY_MAX = 2.0 * math.pi  # rad/s: over-speed trip of the node while active (the task peaks at ≈ 0.35 rad/s)


class CableArmDevice(DeviceModel):
    def __init__(self, params: SimParams | None = None, seed: int | None = 0):
        self.params = params or make_params()
        self.seed = seed
        physics_seq, emg_seq = np.random.SeedSequence(seed).spawn(2)
        self.rng = np.random.default_rng(physics_seq)
        self.emg_rng = np.random.default_rng(emg_seq)
        self.state = initial_state(self.params, self.rng)
        self._observed: SimOutputs | None = None
        self.emg_state = semg.initial_state(self.params.emg, self.emg_rng)
        self._activation: list[tuple[float, float, float, float]] = []  # one per sEMG sample not read yet
        self._emg_recorded = 0  # sEMG samples whose activation is known
        self._emg_emitted = 0
        # what `configure` starts from (``build`` stores the options it was given)
        self.options = SimOptions(patient=self.params.profile, schedule=self.params.schedule, seed=seed,
                                  hum_mV=self.params.emg.hum_mV, mains_hz=self.params.emg.mains_hz)

    def describe(self) -> ModelDescription:
        p = self.params
        plant, patient = p.plant, p.patient
        subject, task, arm = patient.subject, patient.task, patient.arm
        mvc = emg.mvc_envelope(replace(p.emg, hum_mV=0.0, mains_hz=50.0))  # the envelope ignores the hum
        return ModelDescription(
            kind="cable_arm", dof=2, joint_names=["shoulder", "elbow"], joint_min=list(plant.joint_min),
            joint_max=list(plant.joint_max), velocity_max=[VELOCITY_MAX] * 2, torque_max=list(plant.torque_max),
            emg_channels=list(p.emg.channels), emg_rate_hz=p.emg.rate_hz, command_interfaces=["motor_torque"],
            model=pl.model_dict(plant, pl.robot_arm(subject)),
            description="2-DOF cable-driven arm (shoulder, elbow; sagittal plane) with a virtual patient "
                        "(simulated): joint-torque interface, no force sensor; q/qd = joint encoders, motor_q = "
                        "motor encoders (joint side), reference = the task's desired joint angles, EMG = the "
                        "affected arm's biceps, triceps, anterior and posterior deltoid",
            extra={
                "patient_profile": p.profile,
                "impairment": arm.impairment,
                "schedule": p.schedule,
                "schedule_table": [list(entry) for entry in arm.schedule],
                "emg_mvc_mV": [mvc] * len(p.emg.channels),  # per channel, in emg_channels order
                "body_mass_kg": subject.body_mass_kg,
                "height_m": subject.height_m,
                "upper_arm_length_m": subject.upper_arm_length,
                "forearm_length_m": subject.forearm_length,
                "forearm_hand_length_m": subject.forearm_hand_length,
                "task": {"kind": "ellipse", **asdict(task),
                         "frame": "shoulder origin, x forward, y up (m); q1 shoulder flexion from hanging, "
                                  "q2 elbow flexion (rad)"},
                "interaction": "none (no force sensor)",
                "joint_encoder_counts": p.encoders.joint_counts,
                "motor_encoder_counts": p.encoders.motor_counts,
                "encoder_rate_hz": 1.0 / p.encoders.period_s,
                "velocity_cutoff_hz": p.encoders.velocity_cutoff_hz,
                "seed": self.seed,
            })

    def step(self, actuation: Actuation, dt: float) -> None:
        # the node has validated the command (two finite values within the limits)
        torque = actuation.motor_torque if actuation.motor_torque and not actuation.compliant else _NO_TORQUE
        self.state = state = advance(self.params, self.state, torque, dt)
        self._observed = None
        # the activation of this tick holds for the sEMG samples that fall in it (t ≥ 0: int() is floor)
        due = int(state.t * self.params.emg.rate_hz + 1e-6)
        if due > self._emg_recorded:
            activation = state.patient_out.activation
            self._activation.extend([activation] * (due - self._emg_recorded))
            self._emg_recorded = due

    @property
    def outputs(self) -> SimOutputs:
        """Everything about the current state, readings and true values (observed once per state, on
        demand; the node's ``measure`` and ``reference`` read only what they publish)."""
        if self._observed is None:
            self._observed = observe(self.params, self.state)
        return self._observed

    def on_activate(self) -> None:
        self.state = start_session(self.params, self.state)
        self._observed = None

    def configure(self, config: dict) -> None:
        """A new virtual patient (``devices.sim.kinds.CONFIGURABLE``: profile, schedule, patient_params, mains
        hum) while the device is inactive; the subject, the task, the encoders and the plant (the device
        options) stay.

        The plant, encoders, device clock and random streams carry on; the patient starts a session (schedule
        clock from now, the task anchored at the arm's posture, rested) and its held torques and activations
        are recomputed at once, so that no tick after this one uses the old patient's. sEMG samples before
        now keep the activations already recorded (the old patient's); the hum of samples synthesised ahead
        of now is the new one. Errors are raised before anything changes."""
        options = merge_options(self.options, config)
        _check_load(options)
        current = self.params
        params = make_params(options.patient, options.schedule, subject=current.patient.subject,
                             task=current.patient.task, encoders=current.encoders,
                             emg=replace(current.emg, hum_mV=options.hum_mV, mains_hz=options.mains_hz),
                             **options.patient_params)
        # the robot as it was made (a device built from its own SimParams keeps its plant and patient rate)
        params = replace(params, plant=current.plant, patient_period_s=current.patient_period_s)
        state = start_session(params, self.state)
        session, plant = state.session, state.plant
        out, _ = pt.step(params.patient, state.patient, state.t, 0.0, 0.0, session.anchor, plant.q, plant.qd, 0.0)
        state = replace(state, patient_out=out)
        emg_state = semg.retune(current.emg, params.emg, self.emg_state, self._emg_recorded - self._emg_emitted,
                                self.emg_rng)
        self.params, self.options, self.state, self.emg_state = params, options, state, emg_state
        self._observed = None

    def measure(self) -> Measurement:
        e = self.state.encoders
        return Measurement(q=list(e.q), qd=list(e.qd), motor_q=list(e.motor_q), motor_qd=list(e.motor_qd))

    def reference(self) -> tuple[list[float], list[float]]:
        q1, q2, qd1, qd2 = reference(self.params, self.state)
        return [q1, q2], [qd1, qd2]

    def read_emg(self, block: int) -> list[tuple[float, np.ndarray]]:
        n_blocks = len(self._activation) // block
        if n_blocks <= 0:
            return []
        n = n_blocks * block
        activation = np.asarray(self._activation[:n], dtype=float)
        del self._activation[:n]
        samples, self.emg_state = semg.step(self.params.emg, self.emg_state, activation, self.emg_rng)
        rate, start = self.params.emg.rate_hz, self._emg_emitted
        self._emg_emitted += n
        return [((start + i * block) / rate, samples[i * block:(i + 1) * block].T) for i in range(n_blocks)]



SUBJECT_OPTIONS = tuple(f.name for f in fields(Subject))
TASK_OPTIONS = tuple(f.name for f in fields(tk.EllipseTask))
ENCODER_OPTIONS = ("encoder_rate_hz", "velocity_cutoff_hz")
DEVICE_OPTIONS = SUBJECT_OPTIONS + TASK_OPTIONS + ENCODER_OPTIONS


def build(options) -> CableArmDevice:
    """Factory for ``python -m devices.sim cable_arm`` (``devices.sim.kinds.SimOptions``).

    ``patient_params`` set :class:`devices.sim.cable_arm.patient.AffectedArm` fields (the shared impairment
    fields and the arm's gains, limits and passive impedance; per-joint values as two-element lists).
    ``device_params``: the subject (``height_m`` 1.85, ``body_mass_kg`` 83), the task's ellipse
    (``centre_x`` 0.45, ``centre_y`` −0.15, ``radius_x`` 0.10, ``radius_y`` 0.10 m, ``period_s`` 8,
    ``approach_s`` 6, ``ramp_s`` 2 s) and the encoders' ``encoder_rate_hz`` (500) and velocity filter
    ``velocity_cutoff_hz`` (50). ``load_kg`` is the
    curl task's (there is no healthy arm here) and must stay 0.
    """
    unknown = set(options.device_params) - set(DEVICE_OPTIONS)
    if unknown:
        raise ValueError(f"unknown cable_arm device parameter(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(DEVICE_OPTIONS)}")
    _check_load(options)
    dp = options.device_params
    subject = Subject(**{k: float(dp[k]) for k in SUBJECT_OPTIONS if k in dp})
    task = tk.EllipseTask(**{k: float(dp[k]) for k in TASK_OPTIONS if k in dp})
    encoder_rate = float(dp.get("encoder_rate_hz", 500.0))
    if not encoder_rate > 0:
        raise ValueError(f"encoder_rate_hz = {encoder_rate} must be positive")
    encoders = sn.EncoderParams(period_s=1.0 / encoder_rate, velocity_cutoff_hz=float(dp.get("velocity_cutoff_hz", 50.0)))
    params = make_params(options.patient, options.schedule, subject=subject, task=task, encoders=encoders,
                         emg=emg.EmgParams(channels=EMG_CHANNELS,
                                           hum_mV=options.hum_mV, mains_hz=options.mains_hz),
                         **options.patient_params)
    device = CableArmDevice(params, options.seed)
    device.options = options
    return device


def _check_load(options: SimOptions) -> None:
    if options.load_kg:
        raise ValueError("load_kg is a load in the healthy hand of the curl task; the cable arm has no healthy "
                         "arm (leave it 0)")
