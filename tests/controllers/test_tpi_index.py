"""TPI (eq. 17-19), its calibration rule and the stiffness law (eq. 20-23)."""

import math

import numpy as np
import pytest

from controllers.tpi import calibrate_a, derived_mode, rate_limit, tpi_index, tpi_stiffness

SIGMA, KMAX = 16.95, 119.49


def test_science_md_check_values():
    # SCIENCE.md: R_a = 5, R_p = 15, a from the rule, K_d = K_d,min
    K_min = 3.0
    a = calibrate_a(5.0, 15.0, K_min)
    assert a * K_min * (10.0 ** 2 - 5.0 ** 2) - 5.0 == pytest.approx(0.0, abs=1e-12)
    assert tpi_index(0.0, K_min, 5.0, 15.0, a) == pytest.approx(0.999, abs=5e-4)
    assert tpi_index(5.0, K_min, 5.0, 15.0, a) == pytest.approx(0.993, abs=5e-4)
    assert tpi_index(10.0, K_min, 5.0, 15.0, a) == pytest.approx(0.5, abs=1e-12)
    assert tpi_index(15.0, K_min, 5.0, 15.0, a) == pytest.approx(0.0002, abs=5e-5)
    # the closed form, independently: 1 / (1 + exp(a h K - R_a))
    h = 12.0 ** 2 - 25.0
    assert tpi_index(12.0, 7.0, 5.0, 15.0, a) == pytest.approx(1 / (1 + math.exp(a * h * 7.0 - 5.0)), rel=1e-12)


def test_shape_symmetry_and_task_intensity():
    a = calibrate_a(5.0, 15.0, 2.0)
    e = np.linspace(0, 30, 301)
    t = tpi_index(e, 2.0, 5.0, 15.0, a)
    assert np.all(np.diff(t) < 0) and np.all((t > 0) & (t < 1))
    assert np.allclose(tpi_index(-e, 2.0, 5.0, 15.0, a), t)
    # higher K_d: faster fall, the balance point (TPI = 0.5) moves toward R_a
    for K in (4.0, 10.0, 25.0):
        balance = math.sqrt(25.0 + 5.0 / (a * K))
        assert tpi_index(balance, K, 5.0, 15.0, a) == pytest.approx(0.5)
        assert 5.0 < balance < 10.0
        assert tpi_index(10.0, K, 5.0, 15.0, a) < 0.5
    # no overflow far outside the regions
    assert tpi_index(1e4, 100.0, 5.0, 15.0, a) == 0.0


def test_calibration_rejects_bad_radii():
    with pytest.raises(ValueError):
        calibrate_a(15.0, 5.0, 2.0)
    with pytest.raises(ValueError):
        calibrate_a(5.0, 15.0, 0.0)


def test_stiffness_law_modes():
    K_d, human = 8.0, 3.0
    # patient-in-charge: TPI -> 1 gives sigma_min (eq. 21)
    assert tpi_stiffness(1.0, K_d, human, SIGMA, KMAX) == SIGMA
    # robot-in-charge: TPI -> 0 gives sigma_min + K_d (eq. 23)
    assert tpi_stiffness(0.0, K_d, human, SIGMA, KMAX) == pytest.approx(SIGMA + K_d)
    # cooperation: eq. 22 as printed
    T = 0.3
    assert tpi_stiffness(T, K_d, human, SIGMA, KMAX) == pytest.approx(SIGMA + (1 - T) * (K_d - T * human))
    # clipping to the device range
    assert tpi_stiffness(0.5, 1.0, 50.0, SIGMA, KMAX) == SIGMA
    assert tpi_stiffness(0.0, KMAX, 0.0, SIGMA, KMAX) == KMAX


def test_derived_mode_thresholds():
    assert derived_mode(0.95) == "patient_in_charge"
    assert derived_mode(0.9) == "cooperation" and derived_mode(0.1) == "cooperation"
    assert derived_mode(0.05) == "robot_in_charge"
    assert derived_mode(0.7, patient_threshold=0.6) == "patient_in_charge"


def test_rate_limit():
    assert rate_limit(10.0, 100.0, 200.0, 1e-3) == pytest.approx(10.2)
    assert rate_limit(10.0, 9.9, 200.0, 1e-3) == 9.9
    assert rate_limit(10.0, 0.0, 200.0, 1e-3) == pytest.approx(9.8)
