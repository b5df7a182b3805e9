"""Step 1: the null-space component (eq. (5) learn-uns) and its traps."""

import numpy as np
import pytest
from conftest import outputs_by_thread_count
from numpy.testing import assert_allclose

from cclearn import NullSpaceComponent, ProjectionLearner
from cclearn._basis import RadialBasis
from cclearn._null_space import null_space_residuals
from cclearn.metrics import nnce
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
    """Pins the trap of eq. (5) learn-uns: ũ = u explains everything as null-space motion."""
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


def test_arm_trial_whose_weights_once_ran_away_stays_bounded():
    """Regression: one arm trial (xθ constraint, trial 23 of ``cclearn reproduce arm
    --seed 0``) once reached test NNCE 78.6, weights running away on basis functions that
    see almost no data. The rank chosen on held-out rows keeps such directions out."""
    from cclearn._validation import make_rng
    from cclearn.experiments._common import split_seed, trial_seeds
    from cclearn.systems import make_arm

    train_seed, test_seed, model_seed = split_seed(trial_seeds(0, 50)[23], 3)
    train = make_arm("xtheta", 50, random_state=train_seed)
    test = make_arm("xtheta", 50, random_state=test_seed)
    step1, _ = ProjectionLearner(n_basis=100, random_state=model_seed)._steps(make_rng(model_seed))
    step1.fit(train.X, train.U)
    assert nnce(test.U_ns, step1.predict(test.X), test.U) < 0.05


def test_linear_policy_is_exact_for_every_seed():
    """Table 1 reports NNCE ~1e-9 for the linear policy: every trial must be exact, not
    just the median (a fold stuck at cost 1e-3 beside exact ones is left out)."""
    for seed in range(5):
        train = make_toy(150, "linear", random_state=seed)
        test = make_toy(150, "linear", theta=train.info["theta"], random_state=50 + seed)
        model = NullSpaceComponent(16, linear_features=True, random_state=seed)
        model.fit(train.X, train.U)
        assert nnce(test.U_ns, model.predict(test.X), test.U) < 1e-12


def test_fitted_diagnostics():
    data = make_toy(150, "limit_cycle", random_state=7)
    model = NullSpaceComponent(16, n_folds=4, random_state=0).fit(data.X, data.U)
    assert model.n_iter_ > 0
    assert model.stop_reason_ in ("rank_selected", "max_rank")
    assert model.ranks_.shape == (4,) and model.folds_kept_.any()
    assert 0 <= model.validation_cost_ < 0.01
    assert model.cost_ < 0.01 * np.sum(data.U**2)


def test_score_is_the_negative_normalised_cost_and_ranks_models():
    from sklearn.model_selection import KFold, cross_val_score

    from cclearn._null_space import _cost
    from cclearn.metrics import total_variance

    train = make_toy(150, "limit_cycle", random_state=8)
    test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=9)
    model = NullSpaceComponent(16, random_state=0).fit(train.X, train.U)
    expected = -_cost(model.weights_, model.basis_.transform(test.X), test.U) / (
        len(test.U) * total_variance(test.U)
    )
    assert model.score(test.X, test.U) == pytest.approx(expected, rel=1e-12)
    assert -1e-2 < model.score(test.X, test.U) <= 0
    # a shrunken copy of the same field is inconsistent with eq. (5): a lower score
    shrunk = NullSpaceComponent(16).fit(train.X, train.U)
    shrunk.weights_ = 0.5 * model.weights_
    assert shrunk.score(test.X, test.U) < model.score(test.X, test.U)
    scores = cross_val_score(NullSpaceComponent(16, random_state=0), train.X, train.U, cv=KFold(3))
    assert scores.shape == (3,) and np.all(scores <= 0) and np.all(scores > -0.05)


def test_spectral_coordinates_round_trip():
    from cclearn._null_space import _Spectral

    rng = np.random.default_rng(11)
    features = (
        RadialBasis(8).fit(rng.uniform(-1, 1, (60, 2)), rng).transform(rng.uniform(-1, 1, (60, 2)))
    )
    spectral = _Spectral(features)
    coefficients = rng.standard_normal((2, 8))
    weights = spectral.to_weights(coefficients)
    assert_allclose(features @ weights.T, spectral.left @ coefficients.T, atol=1e-10)
    assert_allclose(spectral.from_weights(weights, 8), coefficients, atol=1e-8)


@pytest.mark.parametrize(
    "params, message",
    [
        ({"n_folds": 1}, "n_folds must be at least 2"),
        ({"n_restarts": 2.5}, "n_restarts must be a non-negative integer"),
        ({"growth": 1.0}, "growth must be above 1"),
        ({"rcond": 0.0}, "rcond must lie in"),
        ({"first_rcond": 1e-12}, "first_rcond must be at least rcond"),
        ({"width_scale": 0.0}, "width_scale must be positive"),
    ],
)
def test_bad_parameters_are_rejected(params, message):
    data = make_toy(40, "limit_cycle", random_state=0)
    with pytest.raises(ValueError, match=message):
        NullSpaceComponent(4, **params).fit(data.X, data.U)


def test_too_few_rows_per_fold_is_an_error():
    data = make_toy(9, "limit_cycle", random_state=0)
    with pytest.raises(ValueError, match="at least two rows per fold"):
        NullSpaceComponent(2, n_folds=5).fit(data.X, data.U)


_THREAD_SCRIPT = """
import numpy as np, sys
from cclearn import NullSpaceComponent
from cclearn.systems import make_arm
data = make_arm("xz", 12, random_state=3)
model = NullSpaceComponent(30, random_state=5).fit(data.X, data.U)
sys.stdout.write(model.weights_.tobytes().hex())
"""


def test_same_seed_same_model_whatever_the_thread_count():
    """Regression: the same seed once gave models differing by 0.08 with
    OMP_NUM_THREADS=1 against the default, as step 1 fell into different minima."""
    outputs = outputs_by_thread_count(_THREAD_SCRIPT)
    assert outputs[0] == outputs[1]


_PREDICT_THREAD_SCRIPT = """
import hashlib, sys
import numpy as np
from cclearn import ConstraintModel, NullSpaceComponent, PolicyLearner
from cclearn.systems import make_point_on_surface
data = make_point_on_surface(10, 7, n_constraints=2, random_state=0)
model = NullSpaceComponent(100, n_restarts=0, random_state=0).fit(data.X, data.U)
rng = np.random.default_rng(1)
X = np.repeat(data.X, 7, axis=0)[:2500] + 0.01 * rng.standard_normal((2500, 7))
U = np.repeat(data.U, 7, axis=0)[:2500]
U_ts, U_ns = model.decompose(X, U)
rows = ConstraintModel("state_dependent", 100, n_constraints=1, random_state=0)
rows.fit(data.X, data.U_ns, data.U_ts)
policy = PolicyLearner(n_basis=100, random_state=0).fit(data.X, data.U_ns)
for array in (model.predict(X), U_ns, rows.predict_constraint(X),
              rows.predict_projection(X), policy.predict(X)):
    sys.stdout.write(hashlib.sha256(array.tobytes()).hexdigest() + " ")
"""


def test_predictions_are_the_same_whatever_the_thread_count():
    """Regression: at 2,500 states, 100 features and a 7-D action a threaded matrix
    product rounds differently, and step 1's ũ_ns, the input of step 2, then differed in
    the last bits between one and two BLAS threads (the 7-joint arm's learn α fits found
    another S). Predictions use one BLAS thread."""
    outputs = outputs_by_thread_count(_PREDICT_THREAD_SCRIPT)
    assert outputs[0] == outputs[1]
