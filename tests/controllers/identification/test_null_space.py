"""force_null_space: projector invariants, independent references (pinv, scipy null_space) and the paper."""

import numpy as np
import pytest
from scipy.linalg import null_space

from controllers.identification import force_null_space
from controllers.identification.paper import PAPER_N_F_DIAGONAL, PAPER_N_F_PRINTED, PAPER_T_F


def test_projector_invariants_for_paper_map():
    N = force_null_space(PAPER_T_F)
    assert N.shape == (4, 4)
    np.testing.assert_allclose(PAPER_T_F @ N, 0.0, atol=1e-14)
    np.testing.assert_allclose(N @ N, N, atol=1e-14)
    np.testing.assert_allclose(N, N.T, atol=0)
    # rank k - m = 2: two unit eigenvalues, two zeros
    np.testing.assert_allclose(np.linalg.eigvalsh(N), [0, 0, 1, 1], atol=1e-13)


def test_matches_independent_references():
    rng = np.random.default_rng(1)
    for T in (PAPER_T_F, rng.normal(size=(2, 4)), rng.normal(size=(3, 5))):
        N = force_null_space(T)
        np.testing.assert_allclose(N, np.eye(T.shape[1]) - np.linalg.pinv(T) @ T, atol=1e-12)
        Z = null_space(T)  # orthonormal basis of ker T (SVD)
        np.testing.assert_allclose(N, Z @ Z.T, atol=1e-12)


def test_diagonal_matches_paper_to_printed_precision():
    # The printed diagonal 0.1088, 0.9165, 0.7669, 0.2078 (4 decimals) is reproduced: computed
    # 0.10877, 0.91648, 0.76693, 0.20782.
    d = np.diag(force_null_space(PAPER_T_F))
    np.testing.assert_array_equal(np.round(d, 4), PAPER_N_F_DIAGONAL)
    assert np.all(np.abs(d - PAPER_N_F_DIAGONAL) <= 0.5e-4)


def test_printed_off_diagonals_read_as_one_plus_entry():
    # Erratum evidence: the extracted text prints every off-diagonal as 1 + N_ij (signs and the leading
    # digit lost), e.g. 0.7430 for N_13 = -0.2570. As printed it is not a projector.
    N = force_null_space(PAPER_T_F)
    off = ~np.eye(4, dtype=bool)
    assert np.all(np.abs((N + 1.0)[off] - PAPER_N_F_PRINTED[off]) <= 0.5e-4)
    assert np.max(np.abs(PAPER_N_F_PRINTED @ PAPER_N_F_PRINTED - PAPER_N_F_PRINTED)) > 1.0


def test_null_space_activity_changes_no_force():
    rng = np.random.default_rng(2)
    P = rng.uniform(0, 1, size=(100, 4))
    P_k = P @ force_null_space(PAPER_T_F).T
    np.testing.assert_allclose(P_k @ PAPER_T_F.T, 0.0, atol=1e-13)
    # and P - P_k carries all the force
    np.testing.assert_allclose((P - P_k) @ PAPER_T_F.T, P @ PAPER_T_F.T, atol=1e-13)


@pytest.mark.parametrize("T", [np.ones((2, 4)), np.zeros((2, 4)), np.ones((4, 4)), np.ones(4), [[np.nan, 0, 0, 0], [0, 1, 0, 0]]])
def test_rejects_rank_deficient_or_malformed(T):
    with pytest.raises(ValueError):
        force_null_space(T)
