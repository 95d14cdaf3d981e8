"""fit_force_map / fit_stiffness_map (eq. 17, 22) against numpy lstsq and scipy lsq_linear on seeded data
generated from the paper's T_F and T_c."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from controllers.identification import fit_force_map, fit_stiffness_map, force_null_space, projected_gradient_descent
from controllers.identification.paper import PAPER_K_0, PAPER_T_C, PAPER_T_F

N_SAMPLES = 400
SIGMA_F = 0.02  # N, force-sensor noise
SIGMA_K = 5.0  # N/m, noise of the per-sample stiffness estimate


def _activities(seed, n=N_SAMPLES):
    return np.random.default_rng(seed).uniform(0.0, 1.0, size=(n, 4))


def _ols_standard_errors(X, resid_sigma):
    return resid_sigma * np.sqrt(np.diag(np.linalg.pinv(X.T @ X)))


def test_force_map_equals_lstsq_and_recovers_paper_T_F():
    rng = np.random.default_rng(10)
    P = _activities(11)
    F = P @ PAPER_T_F.T + rng.normal(0.0, SIGMA_F, size=(N_SAMPLES, 2))
    fit = fit_force_map(P, F, tol=1e-13)
    ref = np.linalg.lstsq(P, F, rcond=None)[0].T
    assert fit.converged and fit.iterations < 20000
    np.testing.assert_allclose(fit.T, ref, atol=1e-9)
    # recovery: within 4 OLS standard errors per coefficient, and 0.01 N per unit activity absolute
    se = _ols_standard_errors(P, SIGMA_F)
    assert np.all(np.abs(fit.T - PAPER_T_F) <= 4 * se[None, :])
    assert np.max(np.abs(fit.T - PAPER_T_F)) < 0.01
    # the residual is the noise level
    np.testing.assert_allclose(fit.residual, SIGMA_F, rtol=0.15)


def test_stiffness_map_recovers_the_identifiable_part_of_paper_T_c():
    rng = np.random.default_rng(20)
    N_F = force_null_space(PAPER_T_F)
    P_k = _activities(21) @ N_F.T
    K_end = PAPER_K_0 + P_k @ PAPER_T_C.T + rng.normal(0.0, SIGMA_K, size=(N_SAMPLES, 2))
    fit = fit_stiffness_map(P_k, K_end, PAPER_K_0, tol=1e-13)
    ref = np.linalg.lstsq(P_k, K_end - PAPER_K_0, rcond=None)[0].T  # minimum-norm solution
    assert fit.converged
    np.testing.assert_allclose(fit.T, ref, atol=1e-6)
    # Only T_c N_F is determined by P_k data (P_k in ker T_F); the fit's rows stay in ker T_F ...
    np.testing.assert_allclose(fit.T @ PAPER_T_F.T, 0.0, atol=1e-6)
    # ... and recover T_c N_F within 3 N/m per unit activity (entries up to ~630 N/m)
    target = PAPER_T_C @ N_F
    assert np.max(np.abs(fit.T - target)) < 3.0
    # predictions on fresh null-space activity match the true map (T_c P_k = T_c N_F P_k), within 2 N/m
    P_k_new = _activities(22, 200) @ N_F.T
    assert np.max(np.abs(P_k_new @ fit.T.T - P_k_new @ PAPER_T_C.T)) < 2.0
    # the part of the paper's T_c along the rows of T_F is invisible in the data: 19 % of its norm
    assert np.linalg.norm(PAPER_T_C - target) / np.linalg.norm(PAPER_T_C) == pytest.approx(0.1935, abs=1e-3)


def test_box_constraint_matches_scipy_lsq_linear():
    rng = np.random.default_rng(30)
    P = _activities(31)
    F = P @ PAPER_T_F.T + rng.normal(0.0, SIGMA_F, size=(N_SAMPLES, 2))
    lower, upper = -0.2, 0.6  # active: 0.651, 0.876, -0.319, -0.582 lie outside
    fit = fit_force_map(P, F, lower=lower, upper=upper, tol=1e-13)
    assert fit.converged
    assert np.all(fit.T >= lower) and np.all(fit.T <= upper)
    for row in range(2):
        ref = lsq_linear(P, F[:, row], bounds=(lower, upper), tol=1e-14, method="bvls").x
        np.testing.assert_allclose(fit.T[row], ref, atol=1e-7)


def test_step_iterations_and_validation():
    P = _activities(40, 50)
    F = P @ PAPER_T_F.T
    L = np.linalg.eigvalsh(P.T @ P / 50)[-1]
    with pytest.raises(ValueError):
        fit_force_map(P, F, step=2.0 / L)
    short = fit_force_map(P, F, max_iter=3)
    assert short.iterations == 3 and not short.converged
    # a shorter (but stable) step needs more iterations to the same tolerance
    a = fit_force_map(P, F, tol=1e-9)
    b = fit_force_map(P, F, tol=1e-9, step=0.5 / L)
    assert a.converged and b.converged and b.iterations > a.iterations
    # exact data: residual ~ 0
    assert np.all(a.residual < 1e-6)
    with pytest.raises(ValueError):
        projected_gradient_descent(P, F[:-1])
    with pytest.raises(ValueError):
        fit_stiffness_map(P, F, np.ones(3))
    with pytest.raises(ValueError):
        fit_force_map(P, F, lower=1.0, upper=0.0)
