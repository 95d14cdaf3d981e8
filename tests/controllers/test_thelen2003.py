"""Thelen (2003) curves against the paper's definitions, and the equilibrium solve against scipy.fsolve."""

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from controllers.musculoskeletal import (
    Thelen2003Muscle,
    active_force_length,
    force_velocity,
    passive_force_length,
    tendon_force_length,
    tendon_strain_from_force,
)


def test_active_force_length_gaussian():
    assert active_force_length(1.0) == 1.0
    half = math.sqrt(0.45 * math.log(2.0))  # exp(-d^2/0.45) = 1/2
    assert abs(active_force_length(1 + half) - 0.5) < 1e-12
    assert abs(active_force_length(1 - half) - 0.5) < 1e-12


def test_passive_force_length():
    assert passive_force_length(1.0) == 0.0 and passive_force_length(0.7) == 0.0
    assert abs(passive_force_length(1.6) - 1.0) < 1e-12  # F_o at 0.6 strain
    x = 1.3
    assert abs(passive_force_length(x) - (math.exp(5 * 0.3 / 0.6) - 1) / (math.exp(5) - 1)) < 1e-12


def test_tendon_force_length():
    assert tendon_force_length(0.0) == 0.0 and tendon_force_length(-0.01) == 0.0
    assert abs(tendon_force_length(0.04) - 1.0) < 5e-3  # F_o at 4 % strain (Thelen's rounded constants)
    e_toe = 0.609 * 0.04
    lo, hi = tendon_force_length(e_toe - 1e-9), tendon_force_length(e_toe + 1e-9)
    assert abs(lo - hi) < 1e-6  # continuous at the end of the toe
    slope_toe = (tendon_force_length(e_toe) - tendon_force_length(e_toe - 1e-7)) / 1e-7
    assert abs(slope_toe / (1.712 / 0.04) - 1) < 0.02  # nearly C1 (Thelen's constants)
    for f in (0.0, 0.1, 0.33, 0.5, 1.0, 1.5):
        assert abs(tendon_force_length(tendon_strain_from_force(f)) - f) < 1e-12


def _thelen_velocity(f, a=1.0, fl=1.0, af=0.25, flen=1.4):
    """Thelen (2003) eq. 6: normalised velocity (units of vmax_eff) from the normalised fibre force."""
    if f <= a * fl:
        b = a * fl + f / af
    else:
        b = (2 + 2 / af) * (a * fl * flen - f) / (flen - 1)
    return (f - a * fl) / b


@pytest.mark.parametrize("f", [0.0, 0.1, 0.4, 0.8, 0.999, 1.0, 1.05, 1.2, 1.35, 1.399])
def test_force_velocity_inverts_thelen_eq6(f):
    v = _thelen_velocity(f)
    assert abs(force_velocity(v) - f) < 1e-12


def test_force_velocity_limits():
    assert force_velocity(-1.0) == 0.0 and force_velocity(-2.0) == 0.0
    assert force_velocity(0.0) == 1.0
    assert abs(force_velocity(1e6) - 1.4) < 1e-4
    v = np.linspace(-1, 2, 301)
    assert np.all(np.diff([force_velocity(x) for x in v]) > 0)


MUSCLES = [
    Thelen2003Muscle(1000.0, 0.12, 0.20),
    Thelen2003Muscle(800.0, 0.10, 0.15, pennation_angle=0.35),
]


def _fsolve_equilibrium(m, a, l_mt, guess):
    """Independent solve of the two geometry + force-balance equations in (l_m, l_t)."""
    w = m.optimal_fiber_length * math.sin(m.pennation_angle)

    def eqs(x):
        l_m, l_t = x
        along = math.sqrt(max(l_m ** 2 - w ** 2, 1e-12))
        ln = l_m / m.optimal_fiber_length
        f_m = m.max_isometric_force * (a * active_force_length(ln) + passive_force_length(ln)) * along / l_m
        f_t = m.max_isometric_force * tendon_force_length(l_t / m.tendon_slack_length - 1)
        return [l_t + along - l_mt, (f_t - f_m) / m.max_isometric_force]

    return fsolve(eqs, guess, xtol=1e-12)


@pytest.mark.parametrize("muscle", MUSCLES)
@pytest.mark.parametrize("a", [0.05, 0.3, 1.0])
@pytest.mark.parametrize("stretch", [0.9, 1.0, 1.15])
def test_equilibrium_matches_fsolve(muscle, a, stretch):
    l_mt = stretch * (muscle.optimal_fiber_length * math.cos(muscle.pennation_angle) + muscle.tendon_slack_length)
    eq = muscle.equilibrium(a, l_mt)
    assert eq.converged
    l_m, l_t = _fsolve_equilibrium(muscle, a, l_mt, [eq.fiber_length * 1.02, eq.tendon_length * 0.995])
    assert abs(l_m - eq.fiber_length) < 1e-7
    assert abs(l_t - eq.tendon_length) < 1e-7
    # force balance along the tendon
    along = (eq.active_fiber_force + eq.passive_fiber_force) * math.cos(eq.pennation_angle)
    assert abs(eq.tendon_force - along) < 1e-5 * muscle.max_isometric_force
    # constant-thickness pennation
    w = muscle.optimal_fiber_length * math.sin(muscle.pennation_angle)
    assert abs(eq.fiber_length * math.sin(eq.pennation_angle) - w) < 1e-9


@pytest.mark.parametrize("muscle", MUSCLES)
def test_activation_for_force_inverts_equilibrium(muscle):
    l_mt = 1.02 * (muscle.optimal_fiber_length + muscle.tendon_slack_length)
    for a in (0.0, 0.1, 0.5, 0.9):
        f = muscle.equilibrium(a, l_mt).tendon_force
        if f > 0:
            assert abs(muscle.activation_for_force(f, l_mt) - a) < 1e-6


def test_force_rises_with_activation_and_rigid_limit():
    m = MUSCLES[0]
    l_mt = m.optimal_fiber_length + m.tendon_slack_length
    forces = [m.equilibrium(a, l_mt).tendon_force for a in np.linspace(0, 1, 11)]
    assert np.all(np.diff(forces) > 0)
    # a stiff, short tendon: compliant and rigid solutions nearly coincide
    stiff = Thelen2003Muscle(1000.0, 0.12, 0.01)
    l_mt = 0.12 + 0.01
    fc = stiff.equilibrium(0.7, l_mt).tendon_force
    fr = stiff.equilibrium(0.7, l_mt, rigid_tendon=True).tendon_force
    assert abs(fc - fr) / fr < 0.01


def test_slack_and_degenerate_cases():
    m = MUSCLES[0]
    slack = m.equilibrium(0.0, 0.9 * (m.optimal_fiber_length + m.tendon_slack_length))
    assert slack.tendon_force == 0.0 and slack.converged
    too_short = m.equilibrium(1.0, 0.5 * m.tendon_slack_length)
    assert not too_short.converged and too_short.tendon_force == 0.0
    with pytest.raises(ValueError):
        Thelen2003Muscle(-1.0, 0.1, 0.1)
