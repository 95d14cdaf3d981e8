"""The package's scalar PPC step equals the numpy-matrix reference (``reference.py``), step by step, on
random postures (also near the straight-arm singularity, with the bound's guard acting and with a given
reference acceleration) and along a closed-loop run; the scalar task-space terms equal ``task_model``."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.prescribed_performance import ArmModel, PpcInputs, PpcParams, initial_state, step, task_model
from controllers.prescribed_performance.arm import task_terms

from .reference import reference_step


def assert_outputs_equal(fast, ref, rtol=1e-9, atol=1e-12):
    for name in ref._fields:
        a, b = getattr(fast, name), getattr(ref, name)
        if isinstance(b, (str, bool, int)) and not isinstance(b, float):
            assert a == b, name
        else:
            np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=rtol, atol=atol,
                                       err_msg=name)


@pytest.mark.parametrize("seed", range(5))
def test_task_terms_equal_the_matrix_model(seed):
    rng = np.random.default_rng(seed)
    arm = ArmModel()
    for _ in range(200):
        q = rng.uniform([-0.5, 0.0], [2.5, 2.6])
        if rng.random() < 0.2:
            q[1] = rng.uniform(-1e-3, 1e-3)  # straight arm: the damped inverse
        qd = rng.normal(0.0, 1.5, 2)
        tm, tt = task_model(arm, q, qd), task_terms(arm, tuple(q), tuple(qd))
        np.testing.assert_allclose(tt.x, tm.x, atol=1e-14)
        np.testing.assert_allclose(np.reshape(tt.J, (2, 2)), tm.J, atol=1e-14)
        scale = np.abs(tm.M_x).max()
        np.testing.assert_allclose(np.reshape(tt.M_x, (2, 2)), tm.M_x, rtol=1e-9, atol=1e-12 * scale)
        np.testing.assert_allclose(np.reshape(tt.C_x, (2, 2)), tm.C_x, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(tm.C_x).max()))
        np.testing.assert_allclose(tt.g_x, tm.g_x, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(tm.g_x).max()))


@pytest.mark.parametrize("params", [
    PpcParams(),
    PpcParams(phi_fixed=0.2, rho_0=0.3, delta_0=0.05, delta_1=0.05, tank_initial=0.05),
    PpcParams(adaptation=False, rho_inf=0.25, forced_mode="cooperation"),
], ids=["default", "tight bound, low tank", "fixed"])
def test_random_steps_equal_the_reference(params):
    rng = np.random.default_rng(7)
    fast_state = ref_state = initial_state(params)
    clipped = 0
    for k in range(600):
        q = rng.uniform([0.0, 0.2], [1.5, 2.2])
        q_ref = q + rng.normal(0.0, 0.05 if k % 7 else 0.6, 2)  # now and then far outside the bound
        qdd = tuple(rng.normal(0.0, 2.0, 2)) if k % 3 == 0 else None
        inputs = PpcInputs(q=tuple(q), qd=tuple(rng.normal(0, 1, 2)), q_ref=tuple(q_ref),
                           qd_ref=tuple(rng.normal(0, 1, 2)), qdd_ref=qdd, phi=float(rng.random()))
        fast, fast_state = step(params, fast_state, inputs, 0.002)
        ref, ref_state = reference_step(params, ref_state, inputs, 0.002)
        assert_outputs_equal(fast, ref)
        assert_outputs_equal(fast_state, ref_state)
        clipped += fast.bound_violation
    if params.rho_0 < 1.0:
        assert clipped > 10  # the guard was exercised


def test_a_closed_loop_run_is_the_reference_run():
    from .closed_loop import run

    fast = run(4.0, patient="moderate", schedule="passive")
    import controllers.prescribed_performance as package
    from . import closed_loop

    original = closed_loop.step
    try:
        closed_loop.step = reference_step
        ref = run(4.0, patient="moderate", schedule="passive")
    finally:
        closed_loop.step = original
    assert package.step is original
    np.testing.assert_allclose(fast.torque, ref.torque, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(fast.e, ref.e, rtol=1e-7, atol=1e-12)
