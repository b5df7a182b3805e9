"""Step 2: constraint vectors, the number of constraints and the learnt projection."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import ConstraintModel, ProjectionLearner
from cclearn.metrics import npoe, nppe, subspace_distance
from cclearn.systems import ThreeLinkArm, make_arm, make_synthetic, make_toy


def _assert_projection(N, rank):
    # the learnt rows are orthonormal to rounding except where a new row nearly falls into
    # the span of the earlier ones: there to about 1e-8 (measured 1.2e-8 at one state of
    # the (5, 4) case with NumPy 1.24), which gives N eigenvalues of about ±1e-8
    assert_allclose(N, np.swapaxes(N, 1, 2), atol=1e-12)
    assert_allclose(N @ N, N, rtol=0, atol=1e-7)
    assert_allclose(np.trace(N, axis1=1, axis2=2), rank, atol=1e-9)
    assert (np.linalg.matrix_rank(N, tol=1e-6) == rank).all()


CONSTANT_CASES = [(q, s) for q in range(2, 7) for s in range(q)]
# (6, 5) was an xfail ("greedy fit stops at NPOE ~1e-2"); measured on this code it passes
# deterministically (S = 5, NPOE 7.0e-11, the same digits with 1 and 2 BLAS/OpenMP threads
# and any PYTHONHASHSEED: every fit runs single-threaded), so it is a normal case now.
VARYING_CASES = [(q, s) for q in range(2, 7) for s in range(q)]


@pytest.mark.filterwarnings("ignore::cclearn.IdentifiabilityWarning")  # S = 0 cases warn
@pytest.mark.parametrize(("n_action", "n_constraints"), CONSTANT_CASES)
def test_constant_constraints_of_known_rank(n_action, n_constraints):
    data = make_synthetic(200, n_action, n_constraints, random_state=10 * n_action + n_constraints)
    model = ConstraintModel("state_independent", random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    assert model.n_constraints_ == n_constraints
    N = model.predict_projection(data.X)
    assert npoe(N, data.U_ns, data.U_ts, data.U) < 1e-6
    _assert_projection(N, n_action - n_constraints)
    assert np.max(subspace_distance(data.A, model.predict_constraint(data.X))) < 1e-6


@pytest.mark.filterwarnings("ignore::cclearn.IdentifiabilityWarning")  # S = 0 cases warn
@pytest.mark.parametrize(("n_action", "n_constraints"), VARYING_CASES)
def test_state_dependent_constraints_of_known_rank(n_action, n_constraints):
    data = make_synthetic(
        200,
        n_action,
        n_constraints,
        state_dependent=True,
        variation=0.1,
        random_state=10 * n_action + n_constraints,
    )
    model = ConstraintModel("state_dependent", n_basis=10, linear_features=True, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    assert model.n_constraints_ == n_constraints
    N = model.predict_projection(data.X)
    assert npoe(N, data.U_ns, data.U_ts, data.U) < 1e-6
    _assert_projection(N, n_action - n_constraints)


@pytest.mark.parametrize("constraint", ["xz", "xtheta", "ztheta"])
def test_selection_matrix_on_the_arm_with_true_components(constraint):
    arm = ThreeLinkArm()
    data = make_arm(constraint, n_trajectories=20, random_state=1)
    model = ConstraintModel("selection", jacobian=arm.jacobian, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    assert model.n_constraints_ == 2
    N = model.predict_projection(data.X)
    assert nppe(data.N, N, data.Pi, data.U) < 1e-20
    assert_allclose(model.selection_ @ model.selection_.T, np.eye(2), atol=1e-12)
    # Λ J reproduces the true constraint's row space
    assert np.max(subspace_distance(data.A, model.predict_constraint(data.X))) < 1e-8


def test_fixed_number_of_constraints_and_trace():
    data = make_synthetic(150, 4, 2, random_state=0)
    model = ConstraintModel("state_independent", n_constraints=3, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    assert model.n_constraints_ == 3
    assert model.rank_trace_["combined"].shape == (4,)
    auto = ConstraintModel("state_independent", random_state=0).fit(data.X, data.U_ns, data.U_ts)
    trace = auto.rank_trace_["combined"]
    assert np.argmin(trace) == 2  # the trace shows why S = 2: its minimum
    assert_allclose(trace, auto.rank_trace_["ns"] + auto.rank_trace_["ts"])


@pytest.mark.filterwarnings("ignore::cclearn.IdentifiabilityWarning")  # S = 0 cases warn
def test_zero_constraints_and_full_null_space():
    data = make_synthetic(100, 3, 0, random_state=1)
    model = ConstraintModel("state_dependent", n_basis=5, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    assert model.n_constraints_ == 0
    assert model.predict_constraint(data.X).shape == (100, 0, 3)
    assert_allclose(model.predict_projection(data.X), np.broadcast_to(np.eye(3), (100, 3, 3)))


def _fig4_data(seed=0, n=300, noise=0.05):
    """Paper Fig. 4: u_ts along z, u_ns in the y direction only, true S = 2 (A = xz)."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    U_ts = np.zeros((n, 3))
    U_ts[:, 0] = rng.standard_normal(n)
    U_ts[:, 2] = rng.standard_normal(n)
    U_ns = np.zeros((n, 3))
    U_ns[:, 1] = rng.standard_normal(n)
    # a learnt ũ_ns is never exact: a little of it leaks into the constrained directions
    U_ns += noise * rng.standard_normal((n, 3))
    return X, U_ns, U_ts


def test_each_objective_alone_gets_the_rank_wrong_and_their_sum_does_not():
    """Paper Fig. 4: eq. (7) learn-n-uns alone over-estimates the rank of Ñ (too few
    constraints), eq. (8) learn-n-uts alone under-estimates it (too many), eq.
    (9) learn-n-with-tasks gets it right."""
    X, U_ns, U_ts = _fig4_data()
    found = {}
    for objective in ("ns", "ts", "combined"):
        # tol=0 is Algorithm 1's literal rule: keep a vector while the objective does not grow
        model = ConstraintModel(
            "state_independent", objective=objective, rank_objective=objective, tol=0.0
        )
        found[objective] = model.fit(X, U_ns, U_ts).n_constraints_
    assert found["ns"] < 2  # rank of Ñ above the true 1
    assert found["ts"] > 2  # rank of Ñ below the true 1
    assert found["combined"] == 2


@pytest.mark.parametrize("kind", ["state_independent", "state_dependent"])
def test_rank_is_right_with_five_percent_noise(kind):
    """Noise of 5 % of the data's variance on both components leaves S unchanged."""
    for seed in range(3):
        data = make_synthetic(300, 3, 1, random_state=seed)
        rng = np.random.default_rng(100 + seed)
        sd = np.sqrt(0.05 * np.trace(np.cov(data.U.T)) / 3)
        U_ns = data.U_ns + sd * rng.standard_normal(data.U.shape)
        U_ts = data.U_ts + sd * rng.standard_normal(data.U.shape)
        model = ConstraintModel(kind, n_basis=8, random_state=seed).fit(data.X, U_ns, U_ts)
        assert model.n_constraints_ == 1


def test_toy_end_to_end_recovers_one_constraint():
    train = make_toy(150, "limit_cycle", random_state=0)
    test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=1)
    model = ProjectionLearner("state_independent", n_basis=16, random_state=0)
    model.fit(train.X, train.U)
    assert model.n_constraints_ == 1
    N = model.predict_projection(test.X)
    assert nppe(test.N, N, test.Pi, test.U) < 1e-3
    _assert_projection(N, 1)


def test_large_data_runs_algorithm_1_on_a_subset(monkeypatch):
    # above FIT_SAMPLES rows Algorithm 1 sees a random subset: the fit stays right and
    # seeded, and the caller's arrays are left alone
    from cclearn import _constraints

    data = make_toy(1200, "limit_cycle", random_state=4)
    X, U_ns, U_ts = data.X.copy(), data.U_ns.copy(), data.U_ts.copy()
    monkeypatch.setattr(_constraints, "FIT_SAMPLES", 300)
    model = ConstraintModel("state_independent", random_state=0).fit(X, U_ns, U_ts)
    again = ConstraintModel("state_independent", random_state=0).fit(X, U_ns, U_ts)
    assert model.n_constraints_ == 1
    projection = model.predict_projection(data.X)
    assert nppe(data.N, projection, data.Pi, data.U) < 1e-10
    np.testing.assert_array_equal(projection, again.predict_projection(data.X))
    np.testing.assert_array_equal(X, data.X)
    np.testing.assert_array_equal(U_ns, data.U_ns)
    # a different seed draws a different subset: the fit still agrees to rounding
    other = ConstraintModel("state_independent", random_state=1).fit(X, U_ns, U_ts)
    np.testing.assert_allclose(other.predict_projection(data.X), projection, atol=1e-8)
