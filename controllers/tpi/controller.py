"""TPI variable-stiffness controller for the PVSED, one pure step (SCIENCE.md section 3).

Per step: tracking error -> TPI (eq. 17-19) -> stiffness law (eq. 20), clipped and rate-limited ->
sensorless human torque (eq. 6, with the measured spring torque when the device reports it) -> admittance
deflection of the healthy-arm reference (eq. 24-26) -> reference filter (derivatives up to 4th order) ->
backstepping motor torque (eq. 28-31), its demands kept inside what the VSA and the motor can deliver.
K_d comes from the healthy arm's activations through the elbow model (:func:`reference_stiffness`), or is
passed in precomputed (``TpiInputs.K_d``) when the caller runs the muscle model at a lower rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

from ..musculoskeletal.elbow import (
    FOREARM_COM_FRACTION,
    FOREARM_MASS_FRACTION,
    NOMINAL_BODY_MASS,
    NOMINAL_FOREARM_HAND_LENGTH,
    ElbowModel,
    elbow_stiffness,
)
from .backstepping import BacksteppingGains, BacksteppingLimits, backstepping_control
from .impedance import (
    ImpedanceState,
    CatchUpState,
    ReferenceFilterState,
    catch_up_step,
    impedance_step,
    reference_filter_step,
    reference_jerk_rate,
)
from ..modes import MODES
from .index import calibrate_a, derived_mode, rate_limit, tpi_index, tpi_stiffness
from .plant import PvsedPlant, TorqueObserverState, torque_observer_seed, torque_observer_step

_M_F = FOREARM_MASS_FRACTION * NOMINAL_BODY_MASS
_L_F = FOREARM_COM_FRACTION * NOMINAL_FOREARM_HAND_LENGTH
SPRING_TORQUE_SHARE = 0.85  # of torque_max for the spring; the rest moves the motor frame (J_1 k3 k4 Ups ~ 2.6 N m at 0.1 rad)


def forearm_inertia(m_f: float, l_f: float) -> float:
    """J_h = (2/3) m_f l_f^2 (kg m^2), TPI eq. 7 (the paper's admittance mass; M_m defaults to J_j instead)."""
    return 2.0 / 3.0 * m_f * l_f * l_f


@dataclass(frozen=True)
class TpiParams:
    """Parameters (SI, angles of the TPI in deg). See ``controllers/tpi/schema.py`` for bounds and text.

    alpha, beta, sti_ref_torque define K_d = alpha STI / sti_ref_torque + beta and the human stiffness
    alpha tau_h_hat / sti_ref_torque + beta; they override the elbow model's so that one map serves both.

    Defaults that differ from the paper, each for a measured reason (closed loop with the PVSED simulator,
    tests/controllers/test_tpi_closed_loop.py):

    - k1 = k2 = 10 (paper 0.68, 0.42): the paper's position loop, J_j (1 + k1 k2) ~ 0.7 N m/rad, is far
      below sigma_min, so K^TPI would barely change what the patient feels. But the loop acts through the
      soft VSA: it demands a deflection J_j (1 + k1 k2) / K per radian of link error, ~3 at sigma_min for
      k = 10 (~53 N m/rad loop) but ~28 for k = 30, where 1 deg of error already asks for more than the
      25 deg end stops allow and a 2-period command delay makes the loop oscillate at the torque limit.
    - motor_error_weight w = 50 1/s^2 (paper 1): the Lyapunov weight of the motor errors (see
      backstepping.py). With w = 1 the cross term (K / J_j) delta puts a delayed motor stiffness
      J_1 K^2 / J_j^2 ~ 260 N m/rad (at K_max) into tau_1, a ~44 Hz mode that one period of command delay
      drives unstable; w = 50 leaves ~5 N m/rad and keeps V' <= 0.
    - M_m = J_j (paper: the forearm J_h ~ 0.08 kg m^2): rendering less inertia than the link has makes the
      inertial feed-forward J_j Delta'' amplify every human torque above the admittance's bandwidth by
      J_j / M_m ~ 6.6; a 1 N m tremor at 4.5 Hz then swings the spring by +-20 deg into its end stops.
      The runtime sets M_m to the device's J_j unless given.
    - reference_filter_bandwidth 30 rad/s (60 before): the filter differentiates the healthy-arm IMU
      (0.1 deg noise, 200 Hz steps) four times for the backstepping law; at 60 rad/s that alone was
      ~5 N m RMS of motor-torque chatter, at 30 rad/s ~0.5 N m. The price is the filter's lag on a 4 s
      curl, 6 (w / p)^2 ~ 1.6 % of its amplitude at the fastest point; in closed loop with the patient the
      mean error grew by < 0.1 deg.
    torque_max and deflection_limit_deg bound what the position loop demands (:attr:`limits`);
    catch_up_time_s and catch_up_speed_deg_s shape the start of a session (see :func:`step`).
    """

    R_a: float = 5.0  # deg, as the paper gives the radii
    R_p: float = 15.0  # deg
    K_d_min: float = 2.0
    a: float | None = None  # TPI shape factor; None: calibrated from R_a, R_p, K_d_min (SCIENCE.md §3)
    K_d_fixed: float | None = None  # a constant reference stiffness instead of the sEMG-derived K_d
    alpha: float = 10.0
    beta: float = 1.0
    sti_ref_torque: float = 12.5
    sigma_min: float = 16.95
    k_max: float = 119.49
    v_m: float = 0.7
    M_m: float = 0.53
    patient_threshold: float = 0.9
    robot_threshold: float = 0.1
    stiffness_rate_limit: float = 200.0
    forced_mode: str | None = None
    patient_R_a: float = 50.0
    patient_R_p: float = 100.0
    robot_R_a: float = 0.1
    robot_R_p: float = 0.2
    k1: float = 10.0
    k2: float = 10.0
    k3: float = 100.0
    k4: float = 50.0
    J_j: float = 0.53
    B_j: float = 0.24
    J_1: float = 0.0052
    B_1: float = 0.0021
    m_f: float = _M_F
    l_f: float = _L_F
    torque_filter_hz: float = 15.0
    reference_filter_bandwidth: float = 30.0
    stiffness_derivative_filter_hz: float = 10.0
    torque_max: float = 40.0
    deflection_limit_deg: float = 20.0
    motor_error_weight: float = 50.0
    catch_up_time_s: float = 0.3
    catch_up_speed_deg_s: float = 30.0
    elbow: ElbowModel = field(default_factory=ElbowModel)

    def __post_init__(self) -> None:
        if self.forced_mode is not None and self.forced_mode not in MODES:
            raise ValueError(f"forced_mode must be None or one of {MODES}")
        object.__setattr__(self, "elbow", replace(self.elbow, alpha=self.alpha, beta=self.beta,
                                                  sti_ref_torque=self.sti_ref_torque))

    @classmethod
    def for_subject(cls, body_mass: float, forearm_hand_length: float, **overrides) -> "TpiParams":
        """Per-patient forearm (m_f, l_f) and elbow model from body mass (kg), forearm-and-hand length (m).

        J_j and B_j stay the paper's device values unless overridden (its B_j = 0.24 does not follow from its
        own eq. 8, which gives ~0.9 N m s/rad for this forearm).
        """
        m_f = FOREARM_MASS_FRACTION * body_mass
        l_f = FOREARM_COM_FRACTION * forearm_hand_length
        kw = dict(m_f=m_f, l_f=l_f,
                  elbow=ElbowModel.for_subject(body_mass, forearm_hand_length))
        kw.update(overrides)
        return cls(**kw)

    # the params are frozen: their derived objects are built once per params object, not once per step
    @cached_property
    def plant(self) -> PvsedPlant:
        return PvsedPlant(self.J_j, self.B_j, self.J_1, self.B_1, self.m_f, self.l_f)

    @cached_property
    def gains(self) -> BacksteppingGains:
        return BacksteppingGains(self.k1, self.k2, self.k3, self.k4, self.motor_error_weight)

    @cached_property
    def limits(self) -> BacksteppingLimits:
        """What the position loop may demand: a spring torque the motor can hold with headroom left to move
        its frame (SPRING_TORQUE_SHARE of torque_max), a deflection inside the end stops, tau_1 <= torque_max."""
        return BacksteppingLimits(spring_torque=SPRING_TORQUE_SHARE * self.torque_max,
                                  deflection=math.radians(self.deflection_limit_deg), motor_torque=self.torque_max)


class TpiState(NamedTuple):
    """Controller memory. started False until the first step has seeded the filters from the inputs."""

    started: bool = False
    observer: TorqueObserverState = TorqueObserverState()
    impedance: ImpedanceState = ImpedanceState()
    reference: ReferenceFilterState = ReferenceFilterState()
    stiffness_setpoint: float = 16.95  # N m/rad
    last_stiffness: float = 16.95  # measured K at the previous step (N m/rad)
    stiffness_rate: float = 0.0  # filtered dK/dt (N m/rad/s)
    catch_up: CatchUpState = CatchUpState()  # start-up offset of theta_jd from theta_ref + Delta, decays to 0


class TpiInputs(NamedTuple):
    """theta_j, theta_1 (rad), dtheta_j, dtheta_1 (rad/s): output link (affected forearm) and main motor;
    stiffness: measured VSA stiffness K (N m/rad); theta_ref (rad), dtheta_ref (rad/s): healthy arm;
    activation: (biceps, triceps) of the healthy arm in [0, 1]; K_d: precomputed reference stiffness
    (N m/rad) that replaces the elbow-model evaluation when given; interaction: measured spring torque the
    VSA delivers to the link (N m, incl. its deflection end stops), used instead of K (theta_1 - theta_j)."""

    theta_j: float
    dtheta_j: float
    theta_1: float
    dtheta_1: float
    stiffness: float
    theta_ref: float
    dtheta_ref: float
    activation: tuple[float, float] = (0.0, 0.0)
    K_d: float | None = None
    interaction: float | None = None


class TpiOutputs(NamedTuple):
    """K_d, stiffness_setpoint (N m/rad); tpi (-); mode (one of MODES: the forced mode if one is set, else
    derived from TPI); tau_h_hat, motor_torque (N m); theta_compliant (rad, theta_jd = theta_ref + Delta);
    theta_error_deg (deg, theta_ref - theta_j)."""

    K_d: float
    tpi: float
    stiffness_setpoint: float
    mode: str
    tau_h_hat: float
    theta_compliant: float
    motor_torque: float
    theta_error_deg: float


def initial_state(params: TpiParams) -> TpiState:
    """State before the first sample: stiffness set-point at sigma_min."""
    return TpiState(stiffness_setpoint=params.sigma_min, last_stiffness=params.sigma_min)


def reference_stiffness(params: TpiParams, activation, theta_ref: float) -> float:
    """K_d (N m/rad) from the healthy arm's (biceps, triceps) activations at its elbow angle theta_ref (rad).

    The heavy part of a step (~0.15 ms); callers may run it at a lower rate and pass ``TpiInputs.K_d``.
    """
    return elbow_stiffness(params.elbow, activation, theta_ref)[0]


def mode_radii(params: TpiParams, K_d: float) -> tuple[float, float, float]:
    """(R_a, R_p, K_d used by the TPI) for the current forced mode (SCIENCE.md: forcing by region radii;
    robot-in-charge also sets the reference stiffness to the device maximum)."""
    if params.forced_mode == "patient_in_charge":
        return params.patient_R_a, params.patient_R_p, K_d
    if params.forced_mode == "robot_in_charge":
        return params.robot_R_a, params.robot_R_p, params.k_max
    return params.R_a, params.R_p, K_d


def forced_target(params: TpiParams) -> float | None:
    """Stiffness target of a forced mode: sigma_min (patient-in-charge), k_max (robot-in-charge), else None.

    The paper forces modes through the radii only, which also sets TPI here; but with R_a = 0.1 deg the TPI
    climbs back toward 1 whenever |theta_e| < ~0.08 deg (a good tracker in simulation gets there), and the
    stiffness would sag far below the K = 119.49 of the paper's Fig. 8(c). The target is therefore pinned
    to the mode's end of the range; the rate limit still ramps every change.
    """
    if params.forced_mode == "patient_in_charge":
        return params.sigma_min
    if params.forced_mode == "robot_in_charge":
        return params.k_max
    return None


def step(params: TpiParams, state: TpiState, inputs: TpiInputs, dt: float) -> tuple[TpiOutputs, TpiState]:
    """One control period of length dt (s). Pure: returns (outputs, new state)."""
    if not dt > 0:
        raise ValueError("dt must be positive")
    K = float(inputs.stiffness)
    if not K > 0:
        raise ValueError(f"measured stiffness must be positive, got {K}")
    tau_j = inputs.interaction
    if not state.started:
        # bumpless start (a session may start mid-motion, the arm far from the healthy one): the observer at
        # rest on this sample, the admittance at its equilibrium tau_h_hat / K_m, and the compliant
        # reference where the link is, moving as it moves; the difference to theta_ref + Delta is the
        # catch-up offset, which decays at a bounded speed (catch_up_time_s, catch_up_speed_deg_s)
        observer = torque_observer_seed(params.plant, inputs.theta_j, inputs.dtheta_j, inputs.theta_1, K, tau_j)
        delta0 = observer.rest.value / state.stiffness_setpoint
        state = state._replace(
            started=True, observer=observer, impedance=ImpedanceState(delta0, 0.0),
            reference=ReferenceFilterState(inputs.theta_j, inputs.dtheta_j, 0.0, 0.0),
            last_stiffness=K, stiffness_rate=0.0,
            catch_up=CatchUpState(inputs.theta_j - inputs.theta_ref - delta0, inputs.dtheta_j - inputs.dtheta_ref),
        )
    plant = params.plant

    # sensorless human torque and the rate of the measured stiffness (first-order filtered difference)
    tau_h, observer = torque_observer_step(plant, state.observer, inputs.theta_j, inputs.dtheta_j, inputs.theta_1, K,
                                           dt, 2.0 * math.pi * params.torque_filter_hz, tau_j)
    blend = -math.expm1(-2.0 * math.pi * params.stiffness_derivative_filter_hz * dt)
    dK = state.stiffness_rate + blend * ((K - state.last_stiffness) / dt - state.stiffness_rate)

    # high level: TPI and stiffness
    if params.K_d_fixed is not None:
        K_d = params.K_d_fixed
    elif inputs.K_d is not None:
        K_d = float(inputs.K_d)
    else:
        K_d = reference_stiffness(params, inputs.activation, inputs.theta_ref)
    theta_e_deg = math.degrees(inputs.theta_ref - inputs.theta_j)
    R_a, R_p, K_d_tpi = mode_radii(params, K_d)
    a = params.a if params.a is not None else calibrate_a(R_a, R_p, params.K_d_min)
    tpi = tpi_index(theta_e_deg, K_d_tpi, R_a, R_p, a)
    human_stiffness = params.elbow.stiffness_from_torque(tau_h)
    target = forced_target(params)
    if target is None:
        target = tpi_stiffness(tpi, K_d_tpi, human_stiffness, params.sigma_min, params.k_max)
    setpoint = rate_limit(state.stiffness_setpoint, target, params.stiffness_rate_limit, dt)
    mode = params.forced_mode or derived_mode(tpi, params.patient_threshold, params.robot_threshold)

    # low level: compliant reference and its derivatives, then backstepping
    imp = state.impedance
    catch_up = state.catch_up
    theta_jd = inputs.theta_ref + imp.delta + catch_up.offset
    dtheta_jd = inputs.dtheta_ref + imp.ddelta + catch_up.rate
    ref = state.reference
    r4 = reference_jerk_rate(ref, theta_jd, dtheta_jd, params.reference_filter_bandwidth)
    bs = backstepping_control(plant, params.gains, K, (inputs.theta_j, inputs.dtheta_j, inputs.theta_1, inputs.dtheta_1),
                              (ref.y, ref.y1, ref.y2, ref.y3, r4), dK, 0.0, tau_j, params.limits, tau_h)

    new_state = TpiState(
        started=True,
        observer=observer,
        impedance=impedance_step(imp, tau_h, dt, params.M_m, setpoint, params.v_m),
        reference=reference_filter_step(ref, theta_jd, dtheta_jd, dt, params.reference_filter_bandwidth),
        stiffness_setpoint=setpoint,
        last_stiffness=K,
        stiffness_rate=dK,
        catch_up=catch_up_step(catch_up, dt, params.catch_up_time_s, math.radians(params.catch_up_speed_deg_s)),
    )
    out = TpiOutputs(K_d=K_d, tpi=tpi, stiffness_setpoint=setpoint, mode=mode, tau_h_hat=tau_h,
                     theta_compliant=theta_jd, motor_torque=bs.tau_1, theta_error_deg=theta_e_deg)
    return out, new_state
