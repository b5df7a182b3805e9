"""The paper's error measures against small hand-computed cases."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import metrics


@pytest.fixture
def actions():
    # variance: x column values (1, -1, 1, -1) → 4/3; y column (0, 0, 2, 2) → 4/3; total 8/3
    return np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 2.0], [-1.0, 2.0]])


def test_total_variance(actions):
    assert metrics.total_variance(actions) == pytest.approx(8 / 3)


def test_nppe_by_hand(actions):
    N_true = np.broadcast_to(np.diag([1.0, 0.0]), (4, 2, 2))
    N_pred = np.broadcast_to(np.eye(2), (4, 2, 2))
    Pi = np.array([[1.0, 1.0], [0.0, 2.0], [3.0, 0.0], [0.0, 0.0]])
    # (N_true − N_pred) π = (0, −π_y): squared norms 1, 4, 0, 0 → 5 / (4 · 8/3)
    assert metrics.nppe(N_true, N_pred, Pi, actions) == pytest.approx(5 / (4 * 8 / 3))
    assert metrics.nppe(N_true, N_true, Pi, actions) == 0.0


def test_npoe_by_hand(actions):
    N_pred = np.broadcast_to(np.diag([1.0, 0.0]), (4, 2, 2))
    U_ns = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])  # loses y: 1
    U_ts = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 5.0], [0.0, 0.0]])  # leaks x: 4
    assert metrics.npoe(N_pred, U_ns, U_ts, actions) == pytest.approx(5 / (4 * 8 / 3))


def test_nnce_by_hand(actions):
    U_ns = np.zeros((4, 2))
    U_pred = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [1.0, 1.0]])
    assert metrics.nnce(U_ns, U_pred, actions) == pytest.approx(4 / (4 * 8 / 3))


def test_subspace_distance_ignores_row_order_sign_and_scale():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((5, 2, 4))
    mix = rng.standard_normal((5, 2, 2))  # any invertible mix of the rows
    assert_allclose(metrics.subspace_distance(A, mix @ A), 0.0, atol=1e-7)


def test_subspace_distance_of_orthogonal_lines_and_rank_mismatch():
    a = np.array([[[1.0, 0.0, 0.0]]])
    b = np.array([[[0.0, 1.0, 0.0]]])
    assert metrics.subspace_distance(a, b)[0] == pytest.approx(np.pi / 2)
    tilted = np.array([[[np.cos(0.1), np.sin(0.1), 0.0]]])
    assert metrics.subspace_distance(a, tilted)[0] == pytest.approx(0.1)
    assert metrics.subspace_distance(a, np.zeros((1, 0, 3)))[0] == pytest.approx(np.pi / 2)


def test_metrics_reject_bad_shapes(actions):
    with pytest.raises(ValueError, match="N_pred"):
        metrics.nppe(np.zeros((4, 2, 2)), np.zeros((3, 2, 2)), np.zeros((4, 2)), actions)
    with pytest.raises(ValueError, match="zero variance"):
        metrics.nnce(np.zeros((2, 2)), np.zeros((2, 2)), np.ones((2, 2)))
