"""EMG -> endpoint stiffness, the null-space projector and the mapping (Mapping paper eq. 2, 11, 14-16)."""

import numpy as np
import pytest

from controllers.stiffness_mapping import (K_END0, T_C, T_F, assistance_share, damping, derived_mode,
                                           endpoint_stiffness, mapped_stiffness)
from devices.sim.end_effector import muscles

RNG = np.random.default_rng(7)


def test_endpoint_stiffness_matches_the_simulators_independent_model():
    p = RNG.uniform(0.0, 1.0, size=(50, 4))
    np.testing.assert_allclose(endpoint_stiffness(p), muscles.endpoint_stiffness(p), rtol=1e-12)
    np.testing.assert_allclose(endpoint_stiffness(np.zeros(4)), K_END0)
    # linear in P through T_c N_F: a force-producing activity change leaves K unchanged
    dp = np.asarray(T_F).T @ np.array([0.3, -0.2])
    np.testing.assert_allclose(endpoint_stiffness(p[0] + dp), endpoint_stiffness(p[0]), atol=1e-9)
    # T_c enters linearly
    np.testing.assert_allclose(endpoint_stiffness(p[0], t_c=2 * np.asarray(T_C)) - K_END0,
                               2 * (endpoint_stiffness(p[0]) - K_END0))


def test_mapping_is_clipped_at_the_floor_and_the_ceiling():
    kh = RNG.uniform(100, 800, size=(200, 2))
    ka = RNG.uniform(100, 800, size=(200, 2))
    k = mapped_stiffness(kh, ka, 20.0, 500.0)
    assert k.min() >= 20.0 and k.max() <= 500.0
    inside = (kh - ka > 20.0) & (kh - ka < 500.0)
    np.testing.assert_allclose(k[inside], (kh - ka)[inside])
    assert np.all(mapped_stiffness([300, 300], [400, 500], 0.0, 1e4) == 0.0)  # affected stiffer: floor 0


@pytest.mark.parametrize("K, M, eps, B", [(100.0, 1.0, 0.8, 16.0), (400.0, 0.25, 0.8, 16.0), (0.0, 1.0, 0.8, 0.0),
                                          (317.0, 1.0, 0.8, 28.48719), (1000.0, 2.0, 1.0, 89.4427)])
def test_damping_at_tabulated_points(K, M, eps, B):
    assert float(damping(K, M, eps)) == pytest.approx(B, rel=1e-5)


def test_share_of_assistance_is_what_the_affected_arm_lacks():
    """For P_a = s P_h (the simulator's affected arm), K_enda - K_end0 = s (K_endh - K_end0): share = 1 - s."""
    p_h = muscles.HealthyActivity(muscles.CircleTask()).at(np.array([5.0]))[0]
    kh = endpoint_stiffness(p_h)
    for s in (0.0, 0.25, 0.5, 0.8, 1.0):
        assert assistance_share(kh, endpoint_stiffness(s * p_h)) == pytest.approx(1.0 - s, abs=1e-12)
    assert assistance_share(K_END0, K_END0) == 0.0  # healthy arm relaxed: nothing to assist
    assert assistance_share(kh, np.asarray(kh) + 50.0) == 0.0  # clipped
    assert [derived_mode(s, 0.33, 0.67) for s in (0.1, 0.5, 0.9)] == ["patient_in_charge", "cooperation",
                                                                       "robot_in_charge"]
