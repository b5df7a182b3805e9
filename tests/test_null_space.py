"""Step 1: the null-space component (eq. learn-uns) and its traps."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import NullSpaceComponent, ProjectionLearner
from cclearn.basis import RadialBasis
from cclearn.metrics import nnce
from cclearn.null_space import null_space_residuals
from cclearn.systems import make_toy


def test_residual_is_the_norm_of_eq_learn_uns():
    rng = np.random.default_rng(0)
    U, estimate = rng.standard_normal((20, 3)), rng.standard_normal((20, 3))
    features = np.eye(20)  # one feature per sample: W.T is the estimate itself
    residuals = null_space_residuals(estimate.T, features, U).residuals[:, 0]
    projection = (
        np.einsum("ni,nj->nij", estimate, estimate) / np.sum(estimate**2, 1)[:, None, None]
    )
    direct = np.linalg.norm(np.einsum("nij,nj->ni", projection, U) - estimate, axis=1)
    assert_allclose(np.abs(residuals), direct, rtol=1e-12)


def test_trivial_solution_u_itself_has_zero_cost():
    """Pins the trap of eq. learn-uns: ũ = u explains everything as null-space motion."""
    rng = np.random.default_rng(1)
    U = rng.standard_normal((15, 2))
    cost = np.sum(null_space_residuals(U.T, np.eye(15), U).residuals ** 2)
    assert cost < 1e-25


def test_shrinking_estimate_does_not_reach_zero_cost():
    """Regression: an ε under the norm made ũ ≡ 0 a zero-cost solution. Without it, a
    shrinking ũ along a generic direction keeps the cost of its direction error."""
    rng = np.random.default_rng(2)
    U = rng.standard_normal((30, 2))
    direction = rng.standard_normal((30, 2))
    costs = [
        np.sum(null_space_residuals((scale * direction).T, np.eye(30), U).residuals ** 2)
        for scale in (1e-3, 1e-6, 1e-9)
    ]
    assert min(costs) > 0.1 * np.sum(U**2) / 2 * 0.1


def test_linear_policy_is_exact_with_linear_features():
    data = make_toy(150, "linear", random_state=0)
    model = NullSpaceComponent(16, linear_features=True, random_state=0).fit(data.X, data.U)
    assert nnce(data.U_ns, model.predict(data.X), data.U) < 1e-12


def test_limit_cycle_generalises():
    """Paper Table 1 reports NNCE 8e-4 for this policy; a broken learner is far above."""
    errors = []
    for seed in range(3):
        train = make_toy(150, "limit_cycle", random_state=seed)
        test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=100 + seed)
        model = NullSpaceComponent(16, random_state=seed).fit(train.X, train.U)
        errors.append(nnce(test.U_ns, model.predict(test.X), test.U))
    assert np.median(errors) < 1e-2


def test_decompose_adds_up():
    data = make_toy(60, "limit_cycle", random_state=3)
    model = NullSpaceComponent(8, random_state=0).fit(data.X, data.U)
    U_ts, U_ns = model.decompose(data.X, data.U)
    assert_allclose(U_ts + U_ns, data.U, atol=1e-12)


def test_same_seed_same_model_and_different_seed_differs():
    data = make_toy(80, "sinusoidal", random_state=4)
    a = NullSpaceComponent(8, random_state=7).fit(data.X, data.U).predict(data.X)
    b = NullSpaceComponent(8, random_state=7).fit(data.X, data.U).predict(data.X)
    c = NullSpaceComponent(8, random_state=8).fit(data.X, data.U).predict(data.X)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_basis_rows_sum_to_one_and_stay_finite_far_away():
    rng = np.random.default_rng(5)
    basis = RadialBasis(6).fit(rng.uniform(-1, 1, (50, 2)), rng)
    features = basis.transform(np.array([[0.0, 0.0], [1e3, -1e3]]))
    assert np.isfinite(features).all()
    assert_allclose(features.sum(axis=1), 1.0, atol=1e-12)


def test_linear_features_are_appended():
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, (40, 3))
    basis = RadialBasis(5, linear_features=True).fit(X, rng)
    features = basis.transform(X)
    assert features.shape == (40, 8)
    assert_allclose(features[:, 5:], X)


@pytest.mark.parametrize("n_basis", [1, 2])
def test_tiny_bases_work(n_basis):
    data = make_toy(30, "limit_cycle", random_state=0)
    model = NullSpaceComponent(n_basis, random_state=0).fit(data.X, data.U)
    assert model.predict(data.X).shape == (30, 2)


def test_ridge_keeps_weights_of_unvisited_basis_functions_bounded():
    """Regression: without the ridge, one arm trial (xθ constraint, trial 23 of
    ``cclearn reproduce arm --seed 0``) reached test NNCE 78.6, its weights running away
    on basis functions that see almost no data."""
    from cclearn._validation import make_rng
    from cclearn.experiments._common import split_seed, trial_seeds
    from cclearn.systems import make_arm

    train_seed, test_seed, model_seed = split_seed(trial_seeds(0, 50)[23], 3)
    train = make_arm("xtheta", 50, random_state=train_seed)
    test = make_arm("xtheta", 50, random_state=test_seed)
    step1, _ = ProjectionLearner(n_basis=100, random_state=model_seed)._steps(make_rng(model_seed))
    step1.fit(train.X, train.U)
    assert nnce(test.U_ns, step1.predict(test.X), test.U) < 0.5
