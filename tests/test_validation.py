"""Bad input gets a ValueError naming the problem; the caller's arrays are untouched."""

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from cclearn import ConstraintModel, NullSpaceComponent, ProjectionLearner
from cclearn.systems import ThreeLinkArm, make_arm, make_toy


@pytest.fixture(scope="module")
def toy():
    return make_toy(60, "limit_cycle", random_state=0)


ESTIMATORS = [
    lambda: NullSpaceComponent(5, random_state=0),
    lambda: ProjectionLearner(n_basis=5, random_state=0),
]


@pytest.mark.parametrize("make", ESTIMATORS)
def test_mismatched_rows(make, toy):
    with pytest.raises(ValueError, match="same number of rows"):
        make().fit(toy.X[:-1], toy.U)


@pytest.mark.parametrize("make", ESTIMATORS)
def test_wrong_number_of_dimensions(make, toy):
    with pytest.raises(ValueError, match="2-D array"):
        make().fit(toy.X[:, 0], toy.U)
    with pytest.raises(ValueError, match="2-D array"):
        make().fit(toy.X, toy.U[None])


@pytest.mark.parametrize("make", ESTIMATORS)
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_or_inf(make, toy, bad):
    X = toy.X.copy()
    X[3, 1] = bad
    with pytest.raises(ValueError, match=r"NaN or infinity in 1 row\(s\) \(first: 3\)"):
        make().fit(X, toy.U)


@pytest.mark.parametrize("make", ESTIMATORS)
def test_fewer_samples_than_basis_functions(make, toy):
    with pytest.raises(ValueError, match="at least as many samples as basis functions"):
        make().fit(toy.X[:4], toy.U[:4])


@pytest.mark.parametrize("make", ESTIMATORS)
def test_all_zero_actions(make, toy):
    with pytest.raises(ValueError, match="zero everywhere"):
        make().fit(toy.X, np.zeros_like(toy.U))


def test_one_dimensional_actions(toy):
    with pytest.raises(ValueError, match="at least 2 columns"):
        NullSpaceComponent(5).fit(toy.X, toy.U[:, :1])


def test_fully_constrained_data(toy):
    with pytest.raises(ValueError, match="numerically zero everywhere"):
        ConstraintModel("state_independent").fit(toy.X, np.zeros_like(toy.U), toy.U_ts)


def test_jacobian_of_wrong_shape():
    data = make_arm("xz", n_trajectories=3, random_state=0)
    arm = ThreeLinkArm()
    model = ConstraintModel("selection", jacobian=lambda q: arm.jacobian(q)[:, :, :2])
    with pytest.raises(ValueError, match=r"jacobian\(X\) must have shape \(150, n, 3\)"):
        model.fit(data.X, data.U_ns, data.U_ts)
    with pytest.raises(ValueError, match="needs jacobian"):
        ConstraintModel("selection").fit(data.X, data.U_ns, data.U_ts)
    with pytest.raises(ValueError, match="only with kind='selection'"):
        ConstraintModel("state_dependent", jacobian=arm.jacobian).fit(data.X, data.U_ns, data.U_ts)
    failing = ConstraintModel("selection", jacobian=lambda q: 1 / 0)
    with pytest.raises(ValueError, match="ZeroDivisionError"):
        failing.fit(data.X, data.U_ns, data.U_ts)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"kind": "wiggly"}, "kind must be one of"),
        ({"objective": "both"}, "objective must be one of"),
        ({"rank_objective": "x"}, "rank_objective must be one of"),
        ({"n_constraints": -1}, "n_constraints must be None or a non-negative"),
        ({"n_constraints": 5}, "n_constraints must be at most 2"),
        ({"tol": -1}, "tol must be a non-negative"),
        ({"n_basis": 0}, "n_basis must be a positive integer"),
    ],
)
def test_bad_parameters(toy, params, message):
    with pytest.raises(ValueError, match=message):
        ConstraintModel(**params).fit(toy.X, toy.U_ns, toy.U_ts)


def test_bad_parameters_are_caught_before_the_long_step(toy):
    with pytest.raises(ValueError, match="kind must be one of"):
        ProjectionLearner(kind="wiggly", n_basis=5).fit(toy.X, toy.U)


def test_ts_objective_needs_task_components(toy):
    with pytest.raises(ValueError, match="needs U_ts"):
        ConstraintModel(objective="ts").fit(toy.X, toy.U_ns)


def test_prediction_checks_columns_and_fit_state(toy):
    model = ProjectionLearner(n_basis=5, random_state=0)
    with pytest.raises(NotFittedError):
        model.predict_projection(toy.X)
    model.fit(toy.X, toy.U)
    with pytest.raises(ValueError, match="must have 2 column"):
        model.predict_projection(toy.X[:, :1])


def test_callers_arrays_are_not_modified(toy):
    X, U = toy.X.copy(), toy.U.copy()
    X.flags.writeable = False  # any in-place write would raise
    U.flags.writeable = False
    model = ProjectionLearner(n_basis=5, random_state=0).fit(X, U)
    model.predict_projection(X)
    model.decompose(X, U)
    assert np.array_equal(X, toy.X) and np.array_equal(U, toy.U)
    arm = ThreeLinkArm()
    data = make_arm("xtheta", n_trajectories=3, random_state=0)
    seen = []

    def jacobian(q):
        seen.append(q)
        q[:] = 0  # a careless user function: must not reach the caller's array
        return arm.jacobian(q)

    states = data.X.copy()
    ConstraintModel("selection", jacobian=jacobian).fit(states, data.U_ns, data.U_ts)
    assert np.array_equal(states, data.X)


# ------------------------------------------------------------ one rule for counts and seeds
@pytest.mark.parametrize(
    "make",
    [
        lambda: NullSpaceComponent(5, n_restarts=2.5, random_state=0),
        lambda: ConstraintModel("state_independent", n_restarts=2.5, random_state=0),
        lambda: NullSpaceComponent(5, n_restarts=True, random_state=0),
        lambda: NullSpaceComponent(5.0, random_state=0),
    ],
)
def test_non_integer_counts_are_rejected_not_truncated(make, toy):
    with pytest.raises(ValueError, match="integer"):
        if isinstance(make(), ConstraintModel):
            make().fit(toy.X, toy.U_ns, toy.U_ts)
        else:
            make().fit(toy.X, toy.U)


@pytest.mark.parametrize("bad", [1.5, "0", True, [1, 2]])
def test_one_rule_for_random_state(bad, toy):
    """Estimators and simulated systems accept and reject the same random_state values."""
    with pytest.raises(ValueError, match="random_state must be None, an int"):
        NullSpaceComponent(5, random_state=bad).fit(toy.X, toy.U)
    with pytest.raises(ValueError, match="random_state must be None, an int"):
        make_toy(10, "linear", random_state=bad)


def test_random_state_kinds_accepted_everywhere(toy):
    for seed in (3, np.int64(3), np.random.RandomState(3), np.random.default_rng(3)):
        make_toy(10, "linear", random_state=seed)
        NullSpaceComponent(5, max_iter=1, random_state=seed).fit(toy.X, toy.U)


def test_the_two_integer_streams_are_the_documented_ones():
    from sklearn.utils import check_random_state

    from cclearn._validation import make_rng

    assert make_rng(7, stream="data").random() == np.random.default_rng(7).random()
    seed = check_random_state(7).randint(np.iinfo(np.int32).max)
    assert make_rng(7).random() == np.random.default_rng(seed).random()
    with pytest.raises(ValueError, match="stream"):
        make_rng(7, stream="other")
