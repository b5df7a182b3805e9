"""The closed-form constraint estimator (Armesto et al. 2018): exactness, rank, robustness,
validation, persistence and its use as step 2 of ProjectionLearner."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

import cclearn
from cclearn import ConstraintModel, ProjectionLearner
from cclearn._closed_form import ClosedFormConstraint
from cclearn.metrics import npoe, nppe, subspace_distance
from cclearn.systems import ThreeLinkArm, make_arm, make_synthetic, make_toy

ARM = ThreeLinkArm()


def _assert_projection(N, rank):
    assert_allclose(N, np.swapaxes(N, 1, 2), atol=1e-12)
    assert_allclose(N @ N, N, atol=1e-10)
    assert_allclose(np.trace(N, axis1=1, axis2=2), rank, atol=1e-9)


CONSTANT_CASES = [(q, s) for q in range(2, 7) for s in range(q)]


@pytest.mark.filterwarnings("ignore::cclearn.IdentifiabilityWarning")  # S = 0 cases warn
@pytest.mark.parametrize("with_task", [True, False])
@pytest.mark.parametrize(("n_action", "n_constraints"), CONSTANT_CASES)
def test_constant_constraints_are_recovered_exactly(n_action, n_constraints, with_task):
    data = make_synthetic(200, n_action, n_constraints, random_state=10 * n_action + n_constraints)
    model = ClosedFormConstraint("state_independent")
    model.fit(data.X, data.U_ns, data.U_ts if with_task else None)
    assert model.n_constraints_ == n_constraints
    N = model.predict_projection(data.X)
    assert npoe(N, data.U_ns, data.U_ts, data.U) < 1e-24
    assert nppe(data.N, N, data.Pi, data.U) < 1e-24
    _assert_projection(N, n_action - n_constraints)
    assert np.max(subspace_distance(data.A, model.predict_constraint(data.X))) < 1e-10


@pytest.mark.parametrize("constraint", ["xz", "xtheta", "ztheta"])
def test_selection_matrix_is_recovered_exactly_on_the_arm(constraint):
    data = make_arm(constraint, n_trajectories=20, random_state=1)
    model = ClosedFormConstraint("selection", jacobian=ARM.jacobian).fit(
        data.X, data.U_ns, data.U_ts
    )
    assert model.n_constraints_ == 2
    assert_allclose(model.selection_ @ model.selection_.T, np.eye(2), atol=1e-12)
    # the learnt Λ spans the true selection rows
    true_rows = data.info["selection_rows"]
    assert_allclose(np.linalg.norm(model.selection_ @ true_rows.T, axis=1), 1.0, atol=1e-10)
    test = make_arm(constraint, n_trajectories=10, random_state=2)
    N = model.predict_projection(test.X)
    assert nppe(test.N, N, test.Pi, test.U) < 1e-24
    assert npoe(N, test.U_ns, test.U_ts, test.U) < 1e-24
    assert np.max(subspace_distance(test.A, model.predict_constraint(test.X))) < 1e-10


@pytest.mark.parametrize(("n_action", "n_constraints"), [(2, 1), (3, 1), (3, 2), (4, 2), (5, 3)])
def test_state_dependent_constraints_give_the_rank_and_a_small_error(n_action, n_constraints):
    data = make_synthetic(
        300,
        n_action,
        n_constraints,
        state_dependent=True,
        variation=0.1,
        random_state=10 * n_action + n_constraints,
    )
    model = ClosedFormConstraint("state_dependent", n_basis=10, linear_features=True)
    model.fit(data.X, data.U_ns, data.U_ts)
    assert model.n_constraints_ == n_constraints
    N = model.predict_projection(data.X)
    assert npoe(N, data.U_ns, data.U_ts, data.U) < 5e-3
    _assert_projection(N, n_action - n_constraints)
    # the rank comes from the combined objective: it is lowest at the chosen S
    assert np.argmin(model.rank_trace_["combined"]) == n_constraints


@pytest.mark.parametrize("policy", ["linear", "limit_cycle", "sinusoidal"])
def test_constant_constraint_with_rbf_rows_is_exact_on_the_toy(policy):
    """A constant row times any RBF field is a null row: the per-state SVD still finds S=1."""
    train = make_toy(150, policy, random_state=3)
    test = make_toy(150, policy, theta=train.info["theta"], random_state=4)
    for U_ts in (train.U_ts, None):
        model = ClosedFormConstraint("state_dependent", random_state=0)
        model.fit(train.X, train.U_ns, U_ts)
        assert model.n_constraints_ == 1
        assert len(model.components_) > 1  # many candidates describe the one row
        N = model.predict_projection(test.X)
        assert nppe(test.N, N, test.Pi, test.U) < 1e-12


@pytest.mark.parametrize("constraint", ["xz", "ztheta"])
def test_state_dependent_arm_constraint(constraint):
    train = make_arm(constraint, n_trajectories=30, random_state=5)
    test = make_arm(constraint, n_trajectories=10, random_state=6)
    model = ClosedFormConstraint("state_dependent", n_basis=30, random_state=0)
    model.fit(train.X, train.U_ns, train.U_ts)
    assert model.n_constraints_ == 2
    N = model.predict_projection(test.X)
    assert nppe(test.N, N, test.Pi, test.U) < 0.1
    assert npoe(N, test.U_ns, test.U_ts, test.U) < 0.02


@pytest.mark.parametrize("kind", ["state_independent", "state_dependent"])
def test_rank_is_right_with_five_percent_noise(kind):
    train = make_toy(300, "limit_cycle", noise=0.05, random_state=7)
    test = make_toy(300, "limit_cycle", theta=train.info["theta"], random_state=8)
    model = ClosedFormConstraint(kind, n_basis=8, random_state=0).fit(
        train.X, train.U_ns, train.U_ts
    )
    assert model.n_constraints_ == 1
    N = model.predict_projection(test.X)
    assert nppe(test.N, N, test.Pi, test.U) < 1e-12  # noise is added to π, before N


def test_noisy_components_degrade_gracefully():
    data = make_synthetic(400, 4, 2, random_state=11)
    rng = np.random.default_rng(0)
    errors = []
    for level in (1e-4, 1e-2, 1e-1):
        U_ns = data.U_ns + level * rng.standard_normal(data.U_ns.shape)
        U_ts = data.U - U_ns
        model = ClosedFormConstraint("state_independent").fit(data.X, U_ns, U_ts)
        assert model.n_constraints_ == 2
        errors.append(nppe(data.N, model.predict_projection(data.X), data.Pi, data.U))
    assert errors[0] < errors[1] < errors[2] < 0.05


def test_stationary_rank_uses_tol():
    data = make_synthetic(300, 4, 2, random_state=12)
    rng = np.random.default_rng(1)
    U_ns = data.U_ns + 1e-2 * rng.standard_normal(data.U_ns.shape)
    # noise puts ~1e-4 of the energy along each true row: below tol, the rank is right
    assert (
        ClosedFormConstraint("state_independent", tol=1e-2).fit(data.X, U_ns).n_constraints_ == 2
    )
    # a tolerance below the noise share finds no constraint at all
    assert (
        ClosedFormConstraint("state_independent", tol=1e-8).fit(data.X, U_ns).n_constraints_ == 0
    )


def test_fixed_number_of_constraints():
    data = make_synthetic(150, 4, 2, random_state=0)
    for kind in ("state_independent", "state_dependent"):
        model = ClosedFormConstraint(kind, n_basis=6, n_constraints=3, random_state=0)
        model.fit(data.X, data.U_ns, data.U_ts)
        assert model.n_constraints_ == 3
        assert model.predict_constraint(data.X).shape == (150, 3, 4)
        _assert_projection(model.predict_projection(data.X), 1)
    zero = ClosedFormConstraint("state_independent", n_constraints=0).fit(data.X, data.U_ns)
    assert_allclose(zero.predict_projection(data.X[:3]), np.broadcast_to(np.eye(4), (3, 4, 4)))


def test_agrees_with_the_iterative_model_on_the_toy():
    train = make_toy(150, "limit_cycle", random_state=9)
    iterative = ConstraintModel("state_independent", random_state=0)
    closed = ClosedFormConstraint("state_independent")
    for model in (iterative, closed):
        model.fit(train.X, train.U_ns, train.U_ts)
    assert closed.n_constraints_ == iterative.n_constraints_ == 1
    assert_allclose(
        closed.predict_projection(train.X[:5]),
        iterative.predict_projection(train.X[:5]),
        atol=1e-7,
    )


def test_inputs_are_not_modified():
    data = make_toy(60, "linear", random_state=0)
    X, U_ns, U_ts = data.X.copy(), data.U_ns.copy(), data.U_ts.copy()
    model = ClosedFormConstraint("state_dependent", n_basis=5, random_state=0)
    model.fit(X, U_ns, U_ts)
    model.predict_projection(X)
    assert np.array_equal(X, data.X) and np.array_equal(U_ns, data.U_ns)
    assert np.array_equal(U_ts, data.U_ts)


def test_vectorised_prediction_matches_one_sample_at_a_time():
    data = make_synthetic(120, 3, 1, state_dependent=True, variation=0.2, random_state=3)
    model = ClosedFormConstraint("state_dependent", n_basis=8, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    together = model.predict_projection(data.X[:6])
    single = np.concatenate([model.predict_projection(data.X[i : i + 1]) for i in range(6)])
    assert_allclose(together, single, atol=1e-12)


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"kind": "linear"}, "kind must be one of"),
        ({"n_basis": 0}, "n_basis must be a positive integer"),
        ({"tol": -1.0}, "tol must be a non-negative"),
        ({"ridge": np.nan}, "ridge must be a non-negative"),
        ({"width_scale": 0}, "width_scale must be positive"),
        ({"n_constraints": -1}, "n_constraints must be None or a non-negative integer"),
        ({"n_constraints": 1.5}, "n_constraints must be None or a non-negative integer"),
        ({"linear_features": "yes"}, "linear_features must be True or False"),
        ({"kind": "selection"}, "needs jacobian=f"),
        ({"kind": "state_independent", "jacobian": ARM.jacobian}, "only with kind='selection'"),
    ],
)
def test_bad_parameters_are_refused(params, message):
    data = make_toy(40, "linear", random_state=0)
    with pytest.raises(ValueError, match=message):
        ClosedFormConstraint(**params).fit(data.X, data.U_ns, data.U_ts)


def test_bad_data_is_refused():
    data = make_toy(40, "linear", random_state=0)
    model = ClosedFormConstraint("state_independent")
    with pytest.raises(ValueError, match="U_ns is required"):
        model.fit(data.X, None)
    with pytest.raises(ValueError, match="at least 2 columns"):
        model.fit(data.X, data.U_ns[:, :1])
    with pytest.raises(ValueError, match="same number of rows"):
        model.fit(data.X[:-1], data.U_ns, data.U_ts)
    with pytest.raises(ValueError, match="U_ts must have 2 column"):
        model.fit(data.X, data.U_ns, np.ones((40, 3)))
    with pytest.raises(ValueError, match="NaN or infinity"):
        bad = data.U_ns.copy()
        bad[3, 0] = np.nan
        model.fit(data.X, bad)
    with pytest.raises(ValueError, match="numerically zero"):
        model.fit(data.X, np.zeros((40, 2)), data.U_ts)
    with pytest.raises(ValueError, match="at most 2"):
        ClosedFormConstraint("state_independent", n_constraints=3).fit(data.X, data.U_ns)
    with pytest.raises(ValueError, match="as many samples as basis functions"):
        ClosedFormConstraint("state_dependent", n_basis=50).fit(data.X, data.U_ns)
    model.fit(data.X, data.U_ns, data.U_ts)
    with pytest.raises(ValueError, match="2 column"):
        model.predict_projection(np.ones((3, 5)))


def test_bad_jacobian_is_reported():
    data = make_arm("xz", n_trajectories=2, random_state=0)

    def broken(X):
        raise RuntimeError("no kinematics")

    with pytest.raises(ValueError, match="raised RuntimeError: no kinematics"):
        ClosedFormConstraint("selection", jacobian=broken).fit(data.X, data.U_ns)
    with pytest.raises(ValueError, match="jacobian\\(X\\) must have shape"):
        ClosedFormConstraint("selection", jacobian=lambda X: np.ones((len(X), 3))).fit(
            data.X, data.U_ns
        )


def test_estimator_contract():
    data = make_toy(60, "limit_cycle", random_state=0)
    model = ClosedFormConstraint("state_dependent", n_basis=5, random_state=0)
    with pytest.raises(NotFittedError):
        model.predict_projection(data.X)
    twin = clone(model)
    assert twin.get_params() == model.get_params()
    first = model.fit(data.X, data.U_ns, data.U_ts).predict_projection(data.X)
    again = model.fit(data.X, data.U_ns, data.U_ts).predict_projection(data.X)
    assert np.array_equal(first, again)  # fit is idempotent and seeded
    restored = pickle.loads(pickle.dumps(model))
    assert np.array_equal(restored.predict_projection(data.X), first)


# ----------------------------------------------------------------- persistence
@pytest.mark.parametrize("kind", ["state_independent", "state_dependent"])
def test_round_trip_is_bit_identical(tmp_path, kind):
    data = make_toy(100, "limit_cycle", random_state=0)
    model = ClosedFormConstraint(kind, n_basis=6, linear_features=True, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    path = tmp_path / "closed.npz"
    model.save(path)
    loaded = cclearn.load(path)
    assert type(loaded) is ClosedFormConstraint
    assert loaded.get_params() == model.get_params()
    assert loaded.n_constraints_ == model.n_constraints_
    assert np.array_equal(loaded.predict_projection(data.X), model.predict_projection(data.X))
    for name in ("ns", "ts", "combined"):
        assert np.array_equal(loaded.rank_trace_[name], model.rank_trace_[name])


def test_selection_round_trip_needs_the_jacobian(tmp_path):
    data = make_arm("xtheta", n_trajectories=5, random_state=0)
    model = ClosedFormConstraint("selection", jacobian=ARM.jacobian)
    model.fit(data.X, data.U_ns, data.U_ts)
    path = tmp_path / "selection.npz"
    model.save(path)
    with pytest.raises(ValueError, match="jacobian"):
        cclearn.load(path)
    loaded = cclearn.load(path, jacobian=ARM.jacobian)
    assert np.array_equal(loaded.selection_, model.selection_)
    assert np.array_equal(loaded.predict_projection(data.X), model.predict_projection(data.X))


# -------------------------------------------------------- ProjectionLearner step 2
def test_projection_learner_with_the_closed_form_end_to_end(tmp_path):
    train = make_toy(150, "limit_cycle", random_state=0)
    test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=1)
    model = ProjectionLearner(
        "state_independent", n_basis=16, method="closed_form", random_state=0
    ).fit(train.X, train.U)
    assert isinstance(model.constraint_, ClosedFormConstraint)
    assert model.n_constraints_ == 1
    N = model.predict_projection(test.X)
    assert nppe(test.N, N, test.Pi, test.U) < 1e-2
    # persistence of the chained model goes through the closed form's hooks
    path = tmp_path / "learner.npz"
    model.save(path)
    loaded = cclearn.load(path)
    assert loaded.method == "closed_form"
    assert np.array_equal(loaded.predict_projection(test.X), N)


def test_projection_learner_method_is_validated_and_defaults_to_iterative():
    data = make_toy(40, "linear", random_state=0)
    assert ProjectionLearner().method == "iterative"
    with pytest.raises(ValueError, match="method must be one of"):
        ProjectionLearner(method="magic").fit(data.X, data.U)
