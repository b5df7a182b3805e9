"""PolicyLearner: the objective, identifiability, validation and persistence."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cclearn
from cclearn import metrics
from cclearn._policy import PolicyLearner, policy_residuals
from cclearn.systems import linear_policy, make_toy

MODELS = ("rbf", "local_linear")


def _pooled(policy="limit_cycle", n=150, theta=0.4, angles=3, seed=0):
    sets = [
        make_toy(n, policy, theta=theta + k * np.pi / angles, random_state=seed + k)
        for k in range(angles)
    ]
    return np.vstack([d.X for d in sets]), np.vstack([d.U_ns for d in sets])


@given(
    u=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    pi=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
)
@settings(max_examples=50, deadline=None)
def test_scalar_residual_equals_the_projected_objective(u, pi):
    u, pi = np.array([u]), np.array([pi])
    norm = np.linalg.norm(u)
    if norm < 1e-6:
        return
    P = u.T @ u / norm**2
    direct = np.sum((P @ u[0] - P @ pi[0]) ** 2)
    assert policy_residuals(pi, u)[0] ** 2 == pytest.approx(direct, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_pooled_constraints_identify_the_policy(model):
    X, U = _pooled()
    test = make_toy(400, "limit_cycle", theta=1.0, random_state=99)
    pooled = PolicyLearner(model, 16, random_state=0).fit(X, U).predict(test.X)
    single = PolicyLearner(model, 16, random_state=0).fit(X[:150], U[:150]).predict(test.X)
    assert metrics.nupe(test.Pi, pooled) < 0.02
    # one constraint: π along the normal is never seen
    assert metrics.nupe(test.Pi, single) > 0.2


@pytest.mark.parametrize("model", MODELS)
def test_one_constraint_gives_small_constrained_error(model):
    train = make_toy(300, "limit_cycle", theta=0.4, random_state=0)
    test = make_toy(400, "limit_cycle", theta=0.4, random_state=1)
    Pi = PolicyLearner(model, 16, random_state=0).fit(train.X, train.U_ns).predict(test.X)
    assert metrics.ncpe(test.N, test.Pi, Pi) < 0.01
    # the unobserved component along the normal α̂ stays near zero (ridge)
    alpha = train.info["alpha"]
    assert np.mean((Pi @ alpha) ** 2) < 0.05 * np.mean((test.Pi @ alpha) ** 2)


def test_local_linear_recovers_a_linear_policy_exactly():
    X, U = _pooled("linear", n=60)
    model = PolicyLearner("local_linear", 4, ridge=0.0, random_state=0).fit(X, U)
    grid = np.random.default_rng(0).uniform(-1, 1, (50, 2))
    np.testing.assert_allclose(model.predict(grid), linear_policy(grid), atol=1e-9)
    assert model.cost_ < 1e-20


def test_zero_rows_are_dropped_and_all_zero_rejected():
    X, U = _pooled(n=40)
    U_zero = U.copy()
    U_zero[:10] = 0.0
    model = PolicyLearner(n_basis=8, random_state=0).fit(X, U_zero)
    assert model.n_samples_used_ == U.shape[0] - 10
    reference = PolicyLearner(n_basis=8, random_state=0).fit(X[10:], U[10:])
    np.testing.assert_allclose(model.predict(X), reference.predict(X))
    with pytest.raises(ValueError, match="zero in every row"):
        PolicyLearner(n_basis=2).fit(X, np.zeros_like(U))


def test_inputs_are_not_modified():
    X, U = _pooled(n=30)
    X0, U0 = X.copy(), U.copy()
    model = PolicyLearner(n_basis=5, random_state=0).fit(X, U)
    model.predict(X)
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(U, U0)


@pytest.mark.parametrize(
    "params, message",
    [
        ({"model": "gp"}, "model must be one of"),
        ({"n_basis": 0}, "positive integer"),
        ({"width_scale": -1.0}, "non-negative"),
        ({"width_scale": 0.0}, "positive"),
        ({"ridge": np.nan}, "non-negative"),
        ({"n_basis": 500}, "fewer than n_basis"),
    ],
)
def test_bad_parameters(params, message):
    X, U = _pooled(n=30)
    with pytest.raises(ValueError, match=message):
        PolicyLearner(**params).fit(X, U)


def test_bad_inputs():
    X, U = _pooled(n=30)
    learner = PolicyLearner(n_basis=4)
    bad = X.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        learner.fit(bad, U)
    with pytest.raises(ValueError, match="same number of rows"):
        learner.fit(X[:-1], U)
    with pytest.raises(ValueError, match="2-D"):
        learner.fit(X[:, 0], U)
    with pytest.raises(ValueError, match="required"):
        learner.fit(X, None)
    fitted = learner.fit(X, U)
    with pytest.raises(ValueError, match="column"):
        fitted.predict(np.zeros((3, 5)))


def test_predict_before_fit():
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        PolicyLearner().predict(np.zeros((2, 2)))


@pytest.mark.parametrize("model", MODELS)
def test_save_and_load_round_trip(tmp_path, model):
    X, U = _pooled(n=50)
    fitted = PolicyLearner(model, 9, random_state=3).fit(X, U)
    path = tmp_path / "policy.npz"
    cclearn.save(fitted, path)
    loaded = cclearn.load(path)
    assert type(loaded) is PolicyLearner
    assert loaded.get_params() == fitted.get_params()
    assert loaded.n_samples_used_ == fitted.n_samples_used_ and loaded.cost_ == fitted.cost_
    grid = np.random.default_rng(1).uniform(-2, 2, (40, 2))
    np.testing.assert_array_equal(loaded.predict(grid), fitted.predict(grid))


def test_metrics_nupe_ncpe():
    data = make_toy(100, "limit_cycle", theta=0.3, random_state=0)
    assert metrics.nupe(data.Pi, data.Pi) == 0.0
    assert metrics.ncpe(data.N, data.Pi, data.U_ns) == pytest.approx(0.0, abs=1e-25)
    # a prediction equal to the mean has NUPE (n − 1) / n by the ddof=1 variance
    mean = np.broadcast_to(data.Pi.mean(axis=0), data.Pi.shape)
    assert metrics.nupe(data.Pi, mean) == pytest.approx(0.99)
    # the normal component is invisible to NCPE
    shifted = data.Pi + 3.0 * data.info["alpha"]
    assert metrics.ncpe(data.N, data.Pi, shifted) == pytest.approx(0.0, abs=1e-20)
    assert metrics.nupe(data.Pi, shifted) > 1.0
    with pytest.raises(ValueError, match="column"):
        metrics.nupe(data.Pi, data.Pi[:, :1])
    with pytest.raises(ValueError, match="shape"):
        metrics.ncpe(data.N[:-1], data.Pi, data.Pi)
