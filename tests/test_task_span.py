"""The lower bound on S from the task variation (cclearn._step2.task_span_spectrum and
task_span_rank), with which ``objective="auto"`` fits eq. (7)'s rows in one run where the
data show S >= Q - 1 (issue 8, musts 3 and 7)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cclearn._basis import RadialBasis
from cclearn._step2 import (
    TASK_SPAN_CONTRAST,
    TASK_SPAN_SHARE,
    task_span_rank,
    task_span_spectrum,
)


def _states_and_features(n_samples, n_state, seed, n_basis=12):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (n_samples, n_state))
    return X, RadialBasis(n_basis).fit(X, np.random.default_rng(seed)).transform(X)


def _turning_rows(X, n_rows, n_action):
    """Orthonormal rows per state that turn with x: a rotation in the first two axes by
    an angle of x, applied to the first ``n_rows`` unit vectors."""
    angle = 0.5 * X[:, 0]
    rotation = np.tile(np.eye(n_action), (X.shape[0], 1, 1))
    rotation[:, 0, 0] = rotation[:, 1, 1] = np.cos(angle)
    rotation[:, 0, 1], rotation[:, 1, 0] = -np.sin(angle), np.sin(angle)
    return np.swapaxes(rotation[:, :, :n_rows], 1, 2)  # (n, n_rows, Q)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_action=st.integers(3, 6),
    data=st.data(),
)
def test_variation_along_k_rows_has_q_minus_k_empty_directions(seed, n_action, data):
    """Variation in the span of k rows (constant or turning) leaves the Q − k weakest
    local directions (almost) empty. The bound counts constant rows exactly; rows that
    turn within the smooth functions' reach can count as more (the spectrum averages
    their directions), never as fewer."""
    n_rows = data.draw(st.integers(1, n_action - 1))
    turning = data.draw(st.booleans())
    X, features = _states_and_features(400, 2, seed)
    rows = (_turning_rows(X, n_rows, n_action) if turning
            else np.broadcast_to(np.eye(n_action)[:n_rows], (400, n_rows, n_action)))  # fmt: skip
    coefficients = np.random.default_rng(seed + 1).standard_normal((400, n_rows))
    variation = np.einsum("ns,nsq->nq", coefficients, rows)
    before = variation.copy()
    spectrum = task_span_spectrum(variation, features)
    np.testing.assert_array_equal(variation, before)  # the caller's array is not touched
    assert spectrum.shape == (n_action,)
    assert np.all(spectrum >= 0) and np.isclose(spectrum.sum(), 1.0)
    assert np.all(np.diff(spectrum) >= -1e-12)  # weakest first
    empty = n_action - n_rows
    assert spectrum[:empty].sum() < (0.02 if turning else 1e-10)
    if turning:
        assert task_span_rank(spectrum) >= n_rows
    else:
        assert task_span_rank(spectrum) == n_rows


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise_alone_shows_no_constraint_direction(seed):
    """Noise moves along every direction alike: its directions are within the contrast of
    the weakest, and none counts."""
    X, features = _states_and_features(2000, 2, seed)
    noise = np.random.default_rng(seed).standard_normal((2000, 4))
    spectrum = task_span_spectrum(noise, features)
    assert spectrum[-1] < TASK_SPAN_CONTRAST * spectrum[0]
    assert task_span_rank(spectrum) == 0


def test_a_weak_row_counts_above_the_share_and_not_below():
    weak = [0.0, TASK_SPAN_SHARE * 1.01, 0.3]
    assert task_span_rank(np.array(weak) / np.sum(weak)) == 2
    weak = [0.0, TASK_SPAN_SHARE * 0.5, 1.0]
    assert task_span_rank(np.array(weak) / np.sum(weak)) == 1
    # a direction within the contrast of the weakest does not count, however large
    weak = 0.1
    spectrum = np.array([weak, weak * TASK_SPAN_CONTRAST * 0.99, 0.9 - weak * 3.96])
    assert task_span_rank(spectrum) == 1


def test_no_variation_gives_zeros_and_no_bound():
    _, features = _states_and_features(50, 2, 0)
    spectrum = task_span_spectrum(np.zeros((50, 3)), features)
    np.testing.assert_array_equal(spectrum, np.zeros(3))
    assert task_span_rank(spectrum) == 0
    assert task_span_rank(np.array([1.0])) == 0
