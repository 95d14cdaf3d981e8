"""The virtual patient of the PVSED simulator (SCIENCE.md §6): a healthy arm doing elbow curls and an
affected arm, strapped into the exoskeleton, trying to follow it.

Pure code, explicit state, no clock, no I/O. Angles in rad (0 = forearm hanging, flexion positive),
torques in N·m, times in s.

Healthy (non-paretic) arm — open loop, a pure function of time:
  θ_ref(t): rest at ``theta_low`` for ``rest_s``, then raised-cosine curls between ``theta_low`` and
  ``theta_high`` with period ``period_s`` (defaults 15° … 95°, 4 s, 2 s rest). The torque the curl needs is
  the inverse dynamics of forearm + dumbbell, τ = J θ̈ + B θ̇ + (m_f g l_f + m_L g l_L) sin θ. The muscle
  activations are the ones that produce that torque through a Hill-type muscle model (static Thelen 2003
  muscle-tendon equilibrium, compliant tendon, Pigeon et al. 1996 moment arms): the antagonist stays at a
  constant co-contraction ``co_contraction`` (0.02) and the agonist's activation closes the torque balance
  τ = |τ_BB(a_BB, θ)| − |τ_TB(a_TB, θ)| — the biceps while that takes at least the co-contraction level (all
  of these curls: the torque is a flexion torque throughout), else the triceps with the biceps at the
  co-contraction level; clipped to [0, 1]. From these activations ``emg.py`` synthesises raw sEMG.
  The muscle model is the controller's own (``controllers.musculoskeletal.ElbowModel.for_subject`` with the
  subject's body mass and forearm-and-hand length): the virtual patient and the TPI controller SHARE the
  muscle model, so a closed-loop run tests the K_d pipeline (sEMG synthesis → conditioning → elbow model →
  K_d) for consistency, not against an independent muscle. Force–velocity and activation dynamics are
  neglected, as in the controller's model and TPI eq. 10 (F_CE(a, l_mt)); this is not small: Thelen's
  force–velocity curve at these speeds (peak 1.1 rad/s) would raise the lifting and lower the lowering
  activations by tens of per cent and the mean K_d by about 0.25–0.3 N·m/rad.
  Speed: the activations come from a table a(θ, τ) built once per (subject, arm, task) from the exact solve
  (:func:`muscle_activations`) and interpolated bilinearly (error < 1e-4 in activation, tested).
  Protocol (TPI paper §V): subjects curled the elbow in the sagittal plane lifting a dumbbell of 0 / 1.5 /
  2.5 kg, J_h = 0.08 kg·m² (70 kg and a 0.41 m forearm-and-hand give it; the paper's subjects weighed
  65 ± 10.2 kg). The paper states neither the curl range, nor the period, nor where the dumbbell sits in the
  hand: 15°–95° and 4 s are this simulator's choices; the dumbbell sits at the hand's centre of mass,
  0.79 × forearm-and-hand length from Winter's segment table (see :data:`GRIP_FRACTION`, docs/simulators.md).

Affected (paretic) arm — closed loop with the device, produces the human torque τ_h on the output link:
  it intends the healthy arm's motion delayed by ``delay_s``, θ_int(t) = θ_ref(t − delay), and produces
  τ_vol = J_h θ̈_int + G_h sin θ_j + k_p (θ_int − θ_j) + k_d (θ̇_int − θ̇_j)
  (feed-forward of its own forearm, plus a PD "servo" standing for voluntary correction), saturated at the
  healthy maximal torques and then scaled by strength·participation:
  τ_h = (1 − impairment)·F(t)·p(t)·sat(τ_vol) + τ_tremor + τ_spastic, where
  - F(t) fatigue factor in [fatigue_floor, 1]: dF/dt = −fatigue_rate·effort + recovery_rate·(1 − F),
    effort = |sat(τ_vol)|/τ_max (the drive, as a fraction of maximal voluntary torque);
  - p(t) participation from the behaviour ``schedule`` ((t_start, p), …), default 1 (always active);
  - τ_tremor = A sin(2π f t + φ), φ drawn once from the seed;
  - τ_spastic = b_sp·max(−θ̇_j − v_th, 0): velocity-dependent resistance of spastic elbow flexors to
    being stretched (extension), the common post-stroke pattern (flexion torque opposing extension).
  More impairment → less torque and more lag → larger tracking error without assistance → the device must
  supply more (see tests/devices/sim/pvsed/test_patient.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import NamedTuple

import numpy as np

from controllers.musculoskeletal import ElbowModel
from devices.sim.patient.profiles import Impairment, fatigue_step, participation, spastic_torque, tremor_torque
from devices.sim.pvsed.plant import G, PvsedParams

# --- anthropometrics ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Subject:
    """Anthropometrics shared by both arms (Dempster via the TPI paper).

    body_mass_kg: 70 kg. forearm_hand_length_m: 0.41 m — with these, J_h = (2/3)·m_f·l_f² = 0.080 kg·m²,
    the paper's value, and J_j = J_D + J_h = 0.530 kg·m².
    """

    body_mass_kg: float = 70.0
    forearm_hand_length_m: float = 0.41

    @cached_property
    def forearm_mass(self) -> float:
        """m_f = 0.022 × body mass (kg)."""
        return 0.022 * self.body_mass_kg

    @cached_property
    def forearm_com(self) -> float:
        """l_f = 0.682 × forearm-and-hand length (m), elbow to centre of mass."""
        return 0.682 * self.forearm_hand_length_m

    @cached_property
    def forearm_inertia(self) -> float:
        """J_h = (2/3)·m_f·l_f² about the elbow (kg·m²)."""
        return (2.0 / 3.0) * self.forearm_mass * self.forearm_com**2

    @cached_property
    def forearm_gravity(self) -> float:
        """m_f·g·l_f (N·m): gravity torque of the forearm held horizontal."""
        return self.forearm_mass * G * self.forearm_com

    @cached_property
    def forearm_damping(self) -> float:
        """B_h = 2·J_h·ω·ξ, ω = √(m_f g l_f / J_h), ξ = 0.7 (SCIENCE.md §3), N·m·s/rad (≈ 0.81)."""
        omega = math.sqrt(self.forearm_gravity / self.forearm_inertia)
        return 2.0 * self.forearm_inertia * omega * 0.7


EXO_LINK_INERTIA = 0.45  # J_D, kg·m² (paper)
EXO_LINK_GRAVITY = 0.5 * G * 0.12  # link's own share of G_j: 0.5 kg at 0.12 m (open in the paper; assumed)
EXO_DAMPING = 0.24  # B_j, N·m·s/rad (paper)


def plant_params_for(subject: Subject, **overrides: float) -> PvsedParams:
    """PVSED parameters with the subject's forearm: J_j = J_D + J_h, G_j = (m_f g l_f + link share)."""
    values = dict(J_j=EXO_LINK_INERTIA + subject.forearm_inertia, B_j=EXO_DAMPING,
                  gravity_torque=subject.forearm_gravity + EXO_LINK_GRAVITY)
    values.update(overrides)
    return PvsedParams(**values)


# --- the task -------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CurlTask:
    """Elbow curls: rest ``rest_s`` at theta_low, then θ = lo + (hi − lo)(1 − cos ω(t − rest))/2."""

    theta_low: float = math.radians(15.0)
    theta_high: float = math.radians(95.0)
    period_s: float = 4.0
    rest_s: float = 2.0

    @cached_property
    def omega(self) -> float:
        """Curl angular frequency 2π/period (rad/s)."""
        return 2.0 * math.pi / self.period_s

    @cached_property
    def half_range(self) -> float:
        """(hi − lo)/2 (rad)."""
        return 0.5 * (self.theta_high - self.theta_low)


def curl_reference(task: CurlTask, t):
    """θ_ref, θ̇_ref, θ̈_ref at time(s) ``t`` (scalar or array) → three floats or arrays."""
    t_arr = np.asarray(t, dtype=float)
    tau = np.maximum(t_arr - task.rest_s, 0.0)
    moving = t_arr >= task.rest_s
    w = 2.0 * math.pi / task.period_s
    half = 0.5 * (task.theta_high - task.theta_low)
    theta = task.theta_low + half * (1.0 - np.cos(w * tau))
    rate = np.where(moving, half * w * np.sin(w * tau), 0.0)
    accel = np.where(moving, half * w * w * np.cos(w * tau), 0.0)
    if np.ndim(t) == 0:
        return float(theta), float(rate), float(accel)
    return theta, rate, accel


def curl_reference_scalar(task: CurlTask, t: float) -> tuple[float, float, float]:
    """Scalar fast path of :func:`curl_reference` (no numpy), used at 1 kHz."""
    if t < task.rest_s:
        return task.theta_low, 0.0, 0.0
    w = task.omega
    half = task.half_range
    phase = w * (t - task.rest_s)
    c = math.cos(phase)
    return task.theta_low + half * (1.0 - c), half * w * math.sin(phase), half * w * w * c


# --- healthy arm ----------------------------------------------------------------------------------------


# Where a dumbbell sits in a power grip: at the hand's centre of mass, from Winter, *Biomechanics and Motor
# Control of Human Movement* (4th ed., Table 4.1): forearm 0.146 H and hand 0.108 H long (H: body height),
# the hand's centre of mass 0.506 of its length from the wrist; as a fraction of elbow-to-fingertip length
# (the same table gives the project's m_f = 0.022 × mass and l_f = 0.682 × that length).
FOREARM_OF_HEIGHT, HAND_OF_HEIGHT, HAND_COM_FROM_WRIST = 0.146, 0.108, 0.506
GRIP_FRACTION = (FOREARM_OF_HEIGHT + HAND_COM_FROM_WRIST * HAND_OF_HEIGHT) / (FOREARM_OF_HEIGHT + HAND_OF_HEIGHT)


@dataclass(frozen=True)
class HealthyArm:
    """The non-paretic arm doing the task, optionally with a dumbbell in the hand.

    load_kg: 0 / 1.5 / 2.5 kg (TPI paper), held at ``load_lever_fraction`` × forearm-and-hand length
        from the elbow (:data:`GRIP_FRACTION` ≈ 0.79: the hand's centre of mass, 0.32 m for the default
        subject; the paper does not say).
    co_contraction: activation of the antagonist while the agonist produces the net torque, 0.02 — the
        co-contraction the controller's K_d map was identified with (``sti_ref_torque``,
        tests/controllers/test_elbow.py): the default subject is the one the map was calibrated on. Also the
        floor of the agonist's activation.
    """

    load_kg: float = 0.0
    load_lever_fraction: float = GRIP_FRACTION
    co_contraction: float = 0.02


def healthy_torque(subject: Subject, arm: HealthyArm, task: CurlTask, t):
    """Net elbow torque (N·m) the healthy arm's muscles produce to do the curl (inverse dynamics)."""
    return _curl_torque(subject, arm, *curl_reference(task, t))


def _curl_torque(subject: Subject, arm: HealthyArm, theta, rate, accel):
    lever = arm.load_lever_fraction * subject.forearm_hand_length_m
    inertia = subject.forearm_inertia + arm.load_kg * lever**2
    gravity = subject.forearm_gravity + arm.load_kg * G * lever
    return inertia * accel + subject.forearm_damping * rate + gravity * np.sin(theta)


@lru_cache(maxsize=16)
def healthy_muscles(subject: Subject) -> ElbowModel:
    """The subject's two-muscle elbow (biceps / triceps, Thelen 2003): the controller's own model, scaled to
    the subject's body mass and forearm-and-hand length (``ElbowModel.for_subject``)."""
    return ElbowModel.for_subject(subject.body_mass_kg, subject.forearm_hand_length_m)


def _co_contraction_torques(model: ElbowModel, co_contraction: float, theta: float) -> tuple[float, float]:
    """|τ_BB|, |τ_TB| (N·m) of each muscle at the co-contraction activation, at ``theta`` (rad)."""
    bb = model.biceps.equilibrium(co_contraction, model.biceps_path.length(theta)).tendon_force
    tb = model.triceps.equilibrium(co_contraction, model.triceps_path.length(theta)).tendon_force
    return abs(bb * model.biceps_path.moment_arm(theta)), abs(tb * model.triceps_path.moment_arm(theta))


def _solve(model: ElbowModel, c0: float, theta: float, tau: float, tau_bb0: float, tau_tb0: float) -> tuple[float, float]:
    a_bb = model.biceps.activation_for_force((tau + tau_tb0) / abs(model.biceps_path.moment_arm(theta)),
                                             model.biceps_path.length(theta))
    if a_bb >= c0:  # flexion beyond what the co-contracting pair gives: the biceps closes the balance
        return min(a_bb, 1.0), c0
    a_tb = model.triceps.activation_for_force((tau_bb0 - tau) / abs(model.triceps_path.moment_arm(theta)),
                                              model.triceps_path.length(theta))
    return c0, min(max(a_tb, c0), 1.0)


def muscle_activations(model: ElbowModel, co_contraction: float, theta: float, tau: float) -> tuple[float, float]:
    """Exact activations (a_BB, a_TB) in [0, 1] whose static muscle torques give the net elbow torque ``tau``
    (N·m, flexion positive) at ``theta`` (rad): the antagonist at ``co_contraction``, the agonist solved from
    the muscle-tendon equilibrium (``Thelen2003Muscle.activation_for_force``, analytic)."""
    return _solve(model, co_contraction, theta, tau, *_co_contraction_torques(model, co_contraction, theta))


class ActivationTable(NamedTuple):
    """a(θ, τ) on a regular grid: theta0, dtheta (rad), tau0, dtau (N·m), values (n_theta, n_tau, 2) with
    [biceps, triceps] in the last axis."""

    theta0: float
    dtheta: float
    tau0: float
    dtau: float
    values: np.ndarray

    def __call__(self, theta, tau) -> np.ndarray:
        """Bilinear interpolation at arrays θ, τ (inputs outside the grid are held at its edge): (..., 2)."""
        n_th, n_tau, _ = self.values.shape
        x = np.clip((np.asarray(theta, dtype=float) - self.theta0) / self.dtheta, 0.0, n_th - 1.0)
        y = np.clip((np.asarray(tau, dtype=float) - self.tau0) / self.dtau, 0.0, n_tau - 1.0)
        i = np.minimum(x.astype(np.intp), n_th - 2)
        j = np.minimum(y.astype(np.intp), n_tau - 2)
        fx, fy = (x - i)[..., None], (y - j)[..., None]
        flat = self.values.reshape(-1, 2)
        k = i * n_tau + j  # corners (i, j), (i, j+1), (i+1, j), (i+1, j+1)
        v00, v01 = np.take(flat, k, axis=0), np.take(flat, k + 1, axis=0)
        v10, v11 = np.take(flat, k + n_tau, axis=0), np.take(flat, k + n_tau + 1, axis=0)
        lo = v00 + fy * (v01 - v00)
        return lo + fx * (v10 + fy * (v11 - v10) - lo)


TABLE_DTHETA = math.radians(1.0)  # grid step in angle (rad)
TABLE_DTAU = 0.1  # grid step in torque (N·m)
TABLE_MARGIN_TAU = 1.0  # torque margin around the task's range (N·m)


@lru_cache(maxsize=32)
def activation_table(subject: Subject, arm: HealthyArm, task: CurlTask) -> ActivationTable:
    """The table of :func:`muscle_activations` over the task's angles and the torques it needs (plus a margin),
    built once per (subject, arm, task) — about 20 ms — and cached (the device builds it at start-up)."""
    model = healthy_muscles(subject)
    t = np.linspace(0.0, task.rest_s + task.period_s, 2001)
    tau_needed = healthy_torque(subject, arm, task, t)
    lo_th, hi_th = min(task.theta_low, task.theta_high), max(task.theta_low, task.theta_high)
    thetas = np.arange(math.floor(lo_th / TABLE_DTHETA) - 1, math.ceil(hi_th / TABLE_DTHETA) + 2) * TABLE_DTHETA
    taus = np.arange(math.floor((tau_needed.min() - TABLE_MARGIN_TAU) / TABLE_DTAU),
                     math.ceil((tau_needed.max() + TABLE_MARGIN_TAU) / TABLE_DTAU) + 1) * TABLE_DTAU
    values = np.empty((len(thetas), len(taus), 2))
    for i, th in enumerate(thetas.tolist()):
        pair = _co_contraction_torques(model, arm.co_contraction, th)
        for j, tau in enumerate(taus.tolist()):
            values[i, j] = _solve(model, arm.co_contraction, th, tau, *pair)
    values.flags.writeable = False
    return ActivationTable(float(thetas[0]), TABLE_DTHETA, float(taus[0]), TABLE_DTAU, values)


def healthy_activation(subject: Subject, arm: HealthyArm, task: CurlTask, t) -> np.ndarray:
    """Muscle activations [biceps, triceps] in [0, 1] at time(s) t: shape (2,) or (n, 2)."""
    theta, rate, accel = curl_reference(task, t)
    return activation_table(subject, arm, task)(theta, _curl_torque(subject, arm, theta, rate, accel))


# --- affected arm ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AffectedArm(Impairment):
    """The paretic elbow: the shared impairment fields (``devices.sim.patient.profiles.Impairment``) plus

    kp, kd: voluntary correction gains at full strength, 20 N·m/rad and 3 N·m·s/rad (with J_j = 0.53:
        ≈ 1 Hz, well damped — a deliberately modest human "servo").
    tau_flex_max / tau_ext_max: saturation of the voluntary drive (healthy maxima, N·m).
    schedule: ((t_start_s, participation), …) sorted by time; participation 0 = passive/slacking, 1 = active.
    """

    kp: float = 20.0
    kd: float = 3.0
    tau_flex_max: float = 60.0
    tau_ext_max: float = 40.0
    schedule: tuple[tuple[float, float], ...] = ((0.0, 1.0),)


class AffectedState(NamedTuple):
    """fatigue F in [floor, 1]; tremor_phase φ (rad), drawn once."""

    fatigue: float = 1.0
    tremor_phase: float = 0.0


@dataclass(frozen=True)
class PatientParams:
    subject: Subject = field(default_factory=Subject)
    task: CurlTask = field(default_factory=CurlTask)
    healthy: HealthyArm = field(default_factory=HealthyArm)
    affected: AffectedArm = field(default_factory=AffectedArm)


def affected_initial_state(params: PatientParams, rng: np.random.Generator) -> AffectedState:
    return AffectedState(fatigue=1.0, tremor_phase=float(rng.uniform(0.0, 2.0 * math.pi)))


class AffectedOutputs(NamedTuple):
    """human_torque τ_h (N·m), its voluntary part, the intended angle θ_int (rad), the effort (0…1)."""

    human_torque: float
    voluntary_torque: float
    intended: float
    effort: float


def affected_step(params: PatientParams, state: AffectedState, t: float, theta_j: float, omega_j: float,
                  dt: float, session_time: float | None = None) -> tuple[AffectedOutputs, AffectedState]:
    """The affected arm's torque at time t given the link's angle/velocity; fatigue advanced by dt.

    t: device time (s), the clock of the task; session_time: time since the session started (s), the clock
    of the behaviour schedule (default t)."""
    arm, subject = params.affected, params.subject
    th_i, w_i, a_i = curl_reference_scalar(params.task, t - arm.delay_s)
    drive = (subject.forearm_inertia * a_i + subject.forearm_gravity * math.sin(theta_j)
             + arm.kp * (th_i - theta_j) + arm.kd * (w_i - omega_j))
    drive = min(max(drive, -arm.tau_ext_max), arm.tau_flex_max)
    strength = (1.0 - arm.impairment) * state.fatigue * participation(arm.schedule, t if session_time is None else session_time)
    voluntary = strength * drive
    tremor = tremor_torque(arm, t, state.tremor_phase)
    spastic = spastic_torque(arm, -omega_j)  # flexors stretched by extension resist it with a flexion torque
    effort = abs(drive) / (arm.tau_flex_max if drive >= 0 else arm.tau_ext_max)
    fatigue = fatigue_step(arm, state.fatigue, effort, dt)
    out = AffectedOutputs(human_torque=voluntary + tremor + spastic, voluntary_torque=voluntary,
                          intended=th_i, effort=effort)
    return out, AffectedState(fatigue=fatigue, tremor_phase=state.tremor_phase)
