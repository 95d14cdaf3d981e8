"""TCI and psi_co (eq. 19-21) against hand-computed values from the paper's T_F."""

import numpy as np
import pytest

from controllers.identification import co_contraction_index, co_contraction_rate
from controllers.identification.paper import PAPER_T_F


def test_single_muscle_gives_column_abs_sum():
    # |T_F| e_j summed over X and Y, by hand from the printed T_F
    expected = [0.306 + 0.876, 0.152 + 0.319, 0.185 + 0.583, 0.651 + 0.582]
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1.0
        assert co_contraction_index(PAPER_T_F, e) == pytest.approx(expected[j], abs=1e-12)


def test_vectorised_over_samples_and_antagonists_add():
    P = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0], [0.5, 0.0, 0.5, 0.0]])
    tci = co_contraction_index(PAPER_T_F, P)
    assert tci.shape == (3,)
    # all-ones: sum of |entries| = 3.654; biceps + triceps at 0.5: (1.182 + 0.768) / 2 = 0.975
    np.testing.assert_allclose(tci, [0.0, 3.654, 0.975], atol=1e-12)
    # co-contraction that cancels in force still raises TCI: net force of [1,0,1,0] in X is 0.121 N
    # but TCI is 1.95 N
    assert abs((PAPER_T_F @ [1, 0, 1, 0])[0]) < 0.2 < co_contraction_index(PAPER_T_F, [1, 0, 1, 0])


def test_rate_is_normalised_and_clipped():
    psi = co_contraction_rate(np.array([-1.0, 0.5, 1.0, 2.0, 3.0, 9.0]), 1.0, 3.0)
    np.testing.assert_allclose(psi, [0.0, 0.0, 0.0, 0.5, 1.0, 1.0])
    assert co_contraction_rate(1.5, 1.0, 3.0) == pytest.approx(0.25)
    P = np.random.default_rng(0).uniform(0, 1, size=(50, 4))
    psi = co_contraction_rate(co_contraction_index(PAPER_T_F, P), 0.0, 3.654)
    assert psi.shape == (50,) and np.all((psi >= 0) & (psi <= 1))


@pytest.mark.parametrize("lo,hi", [(1.0, 1.0), (2.0, 1.0), (0.0, np.inf), (np.nan, 1.0)])
def test_rate_rejects_bad_range(lo, hi):
    with pytest.raises(ValueError):
        co_contraction_rate(1.0, lo, hi)


def test_index_rejects_wrong_shape():
    with pytest.raises(ValueError):
        co_contraction_index(PAPER_T_F, np.ones(3))
