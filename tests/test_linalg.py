"""The shared linear algebra: N = I − A⁺A and the column space of features."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn._linalg import column_space, null_space_projection


def _is_projection(N, rank):
    assert_allclose(N, np.swapaxes(N, -1, -2), atol=1e-14)
    assert_allclose(N @ N, N, atol=1e-13)
    assert (np.linalg.matrix_rank(N, tol=1e-10) == rank).all()


@pytest.mark.parametrize(("n_action", "n_constraints"), [(2, 1), (3, 2), (5, 3), (4, 0)])
def test_projection_of_general_and_orthonormal_rows(n_action, n_constraints):
    rng = np.random.default_rng(n_action + n_constraints)
    A = rng.standard_normal((30, n_constraints, n_action))
    N = null_space_projection(A)
    _is_projection(N, n_action - n_constraints)
    assert_allclose(np.einsum("nsq,nqr->nsr", A, N), 0.0, atol=1e-12)
    rows = np.linalg.qr(np.swapaxes(A, 1, 2))[0].swapaxes(1, 2) if n_constraints else A
    assert_allclose(null_space_projection(rows, orthonormal_rows=True), N, atol=1e-12)


def test_single_matrix():
    N = null_space_projection(np.array([[1.0, 0.0]]))
    assert_allclose(N, [[0.0, 0.0], [0.0, 1.0]])


def test_column_space_is_an_orthonormal_span_that_drops_dependent_columns():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(40, 3))
    features = np.hstack([base, base @ rng.normal(size=(3, 2))])  # rank 3 of 5 columns
    span = column_space(features)
    assert span.shape == (40, 3)
    np.testing.assert_allclose(span.T @ span, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(span @ (span.T @ features), features, atol=1e-10)
    assert column_space(np.zeros((6, 2))).shape == (6, 0)
    assert column_space(np.zeros((0, 2))).shape == (0, 0)
