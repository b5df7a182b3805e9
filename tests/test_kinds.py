"""The per-kind objects of step 2 (cclearn._kinds), one interface for three kinds."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import ClosedFormConstraint, ConstraintModel
from cclearn._kinds import (
    KIND_CLASSES,
    Selection,
    StateDependent,
    StateIndependent,
    VectorField,
    make_kind,
)
from cclearn.systems import ThreeLinkArm, make_arm

N_SAMPLES, N_ACTION, N_TASK = 30, 4, 3


def _jacobian(X):
    """A smooth, full-rank (n, 3, 4) Jacobian of 2-D states."""
    rows = np.stack(
        [
            np.stack([np.cos(X[:, 0]), np.sin(X[:, 1]), 1 + 0 * X[:, 0], X[:, 0]], 1),
            np.stack([X[:, 1], np.cos(X[:, 1]), -np.sin(X[:, 0]), 1 + 0 * X[:, 0]], 1),
            np.stack([1 + 0 * X[:, 0], X[:, 0] * X[:, 1], np.cos(X[:, 0]), -X[:, 1]], 1),
        ],
        1,
    )
    return rows


def _kinds():
    return [
        StateIndependent(5, 1.0, False, None),
        StateDependent(5, 1.0, False, None),
        Selection(5, 1.0, False, _jacobian),
        VectorField(5, 1.0, False, None),
    ]


def _design(kind, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (N_SAMPLES, 2))
    return X, kind.fit_design(X, N_ACTION, rng)


def _orthonormal_previous(rng, n, s, q):
    rows = np.linalg.qr(rng.standard_normal((n, q, q)))[0][:, :, :s]
    return np.swapaxes(rows, 1, 2)


def _numeric_jacobian(f, theta, h=1e-6):
    columns = []
    for j in range(theta.shape[1]):
        step = np.zeros_like(theta)
        step[:, j] = h
        columns.append((f(theta + step) - f(theta - step)) / (2 * h))
    return np.stack(columns, axis=-1)


def test_make_kind_builds_one_object_per_name_and_rejects_others():
    for name, cls in KIND_CLASSES.items():
        jacobian = _jacobian if name == "selection" else None
        kind = make_kind(ConstraintModel(name, jacobian=jacobian))
        assert type(kind) is cls and kind.name == name
    assert set(KIND_CLASSES) == {
        "state_independent",
        "state_dependent",
        "selection",
        "vector_field",
    }
    with pytest.raises(ValueError, match="kind"):
        make_kind(ConstraintModel("curved"))


@pytest.mark.parametrize("kind", _kinds(), ids=lambda k: k.name)
def test_designs_at_the_training_states_and_at_new_ones_agree(kind):
    X, design = _design(kind)
    assert design.features.shape[0] == N_SAMPLES
    again = kind.design_at(X, design.basis, N_ACTION, design.n_task)
    assert_allclose(again.features, design.features, rtol=0, atol=0)
    if isinstance(kind, Selection):
        assert design.n_task == N_TASK and design.basis is None
        assert_allclose(again.jacobians, _jacobian(X))
    else:
        assert design.jacobians is None and design.n_task == N_ACTION
    assert isinstance(kind, StateDependent) == (design.basis is not None)


def test_state_dependent_design_needs_enough_samples():
    kind = StateDependent(40, 1.0, False, None)
    with pytest.raises(ValueError, match="at least as many samples as basis functions"):
        kind.fit_design(np.zeros((10, 2)), N_ACTION, np.random.default_rng(0))


@pytest.mark.parametrize("kind", _kinds(), ids=lambda k: k.name)
def test_vectors_are_unit_orthogonal_and_their_derivative_is_right(kind):
    rng = np.random.default_rng(3)
    X, design = _design(kind)
    if isinstance(kind, Selection):
        rows = np.linalg.qr(rng.standard_normal((N_TASK, N_TASK)))[0][:1]
        previous = np.einsum("st,ntq->nsq", rows, design.jacobians)
        previous /= np.linalg.norm(previous, axis=2, keepdims=True)
    else:
        rows = np.zeros((0, N_TASK))
        previous = _orthonormal_previous(rng, N_SAMPLES, 1, N_ACTION)
    free = kind.free_directions(previous, rows)
    assert_allclose(free.T @ free, np.eye(free.shape[1]), atol=1e-12)
    start = free @ rng.standard_normal(free.shape[1])
    frame = kind.frame(free, start)
    n_angles = kind.n_angles(free, N_ACTION)
    expected = {Selection: free.shape[1] - 1, VectorField: N_ACTION}.get(type(kind), N_ACTION - 1)
    assert n_angles == expected
    vector_map = kind.vector_map(frame, previous, rows, design.jacobians)
    theta = rng.uniform(0.3, 2.8, (N_SAMPLES, n_angles))
    direction, row = vector_map(theta)
    assert_allclose(np.linalg.norm(direction.alpha, axis=1), 1.0, atol=1e-12)
    assert_allclose(np.einsum("nsq,nq->ns", previous, direction.alpha), 0.0, atol=1e-12)
    numeric = _numeric_jacobian(lambda t: vector_map(t, derivative=False)[0].alpha, theta)
    assert_allclose(direction.d_alpha, numeric, atol=1e-7)
    if isinstance(kind, Selection):  # a new row of Λ, orthogonal to the earlier rows
        assert_allclose(np.linalg.norm(row), 1.0, atol=1e-12)
        assert_allclose(rows @ row, 0.0, atol=1e-12)
    else:
        assert row is None


@pytest.mark.parametrize("kind", _kinds(), ids=lambda k: k.name)
def test_the_start_weights_point_along_the_start_direction(kind):
    """θ = π/2 (v = e_Q for the field) at the start: the vector is the start direction
    itself (no earlier rows)."""
    rng = np.random.default_rng(4)
    X, design = _design(kind)
    previous = np.zeros((N_SAMPLES, 0, N_ACTION))
    rows = np.zeros((0, design.n_task))
    free = kind.free_directions(previous, rows)
    start = free @ rng.standard_normal(free.shape[1])
    frame = kind.frame(free, start)
    weights = kind.start_weights(kind.n_angles(free, N_ACTION), design.features.shape[1])
    direction, row = kind.vector_map(frame, previous, rows, design.jacobians)(
        design.features @ weights.T, derivative=False
    )
    unit_start = start / np.linalg.norm(start)
    if isinstance(kind, Selection):
        assert_allclose(row, unit_start, atol=1e-12)
    else:
        assert_allclose(
            direction.alpha, np.broadcast_to(unit_start, direction.alpha.shape), atol=1e-12
        )


def test_charted_starts_are_principal_directions_then_random():
    rng = np.random.default_rng(5)
    U_ns = rng.standard_normal((50, N_ACTION)) * [3.0, 2.0, 1.0, 0.1]
    W_ts = 0.01 * rng.standard_normal((50, N_ACTION))
    free = np.eye(N_ACTION)
    for kind in (StateDependent(5, 1.0, False, None), StateIndependent(5, 1.0, False, None)):
        starts = kind.vector_starts(free, U_ns, W_ts, "ns", 2, np.random.default_rng(0))
        assert len(starts) == N_ACTION + 2
        # the first start minimises the fitted objective αᵀ C α over unit α
        C = U_ns.T @ U_ns - (W_ts.T @ W_ts if kind.ranks_starts else 0.0)
        assert_allclose(starts[0] @ C @ starts[0], np.linalg.eigvalsh(C)[0], rtol=1e-12)
    # the kind that ranks its starts by eq. (9) uses the task term even for objective "ns"
    big_ts = np.zeros((50, N_ACTION))
    big_ts[:, 0] = 100.0 * rng.standard_normal(50)
    ranked = StateIndependent(5, 1.0, False, None).vector_starts(
        free, U_ns, big_ts, "ns", 0, np.random.default_rng(0)
    )
    plain = StateDependent(5, 1.0, False, None).vector_starts(
        free, U_ns, big_ts, "ns", 0, np.random.default_rng(0)
    )
    assert abs(ranked[0][0]) > 0.99 and abs(plain[0][0]) < 0.1


def test_selection_starts_are_the_free_task_directions():
    free = np.linalg.qr(np.random.default_rng(6).standard_normal((N_TASK, 2)))[0]
    starts = Selection(5, 1.0, False, _jacobian).vector_starts(
        free, None, None, "ns", 1, np.random.default_rng(0)
    )
    assert len(starts) == 3
    assert_allclose(np.array(starts[:2]).T, free)


@pytest.mark.parametrize("kind", _kinds(), ids=lambda k: k.name)
def test_closed_form_lift_and_metric_are_the_row_energies(kind):
    """wᵀ(ZᵀZ)w = Σ_n (a_w(x_n)ᵀ u_n)² and wᵀ D w = Σ_n ‖a_w(x_n)‖², a_w(x) = Φ(x)ᵀ w."""
    rng = np.random.default_rng(7)
    X, design = _design(kind)
    regressors = kind.regressors(design)
    shape = kind.component_shape(regressors, N_ACTION)
    U = rng.standard_normal((N_SAMPLES, N_ACTION))
    w = rng.standard_normal(shape)
    if isinstance(kind, Selection):
        rows = np.einsum("t,ntq->nq", w[0], design.jacobians)
    else:
        rows = design.features @ w
    Z = kind.lift(regressors, U)
    assert_allclose(np.sum((Z @ w.ravel()) ** 2), np.sum(np.einsum("nq,nq->n", rows, U) ** 2))
    D = kind.row_metric(regressors, N_ACTION)
    assert_allclose(w.ravel() @ D @ w.ravel(), np.sum(rows**2))


@pytest.mark.parametrize("kind", _kinds(), ids=lambda k: k.name)
def test_closed_form_nested_rows_are_orthonormal_and_nested(kind):
    rng = np.random.default_rng(8)
    X, design = _design(kind)
    regressors = kind.regressors(design)
    shape = kind.component_shape(regressors, N_ACTION)
    components = rng.standard_normal((3, *shape))
    weights = np.array([1.0, 0.5, 0.25])
    rows = kind.nested_rows(regressors, components, weights, 2)
    assert rows.shape == (N_SAMPLES, 2, N_ACTION)
    assert_allclose(
        np.einsum("nsq,ntq->nst", rows, rows),
        np.broadcast_to(np.eye(2), (N_SAMPLES, 2, 2)),
        atol=1e-12,
    )
    first = kind.nested_rows(regressors, components, weights, 1)
    assert_allclose(np.abs(np.einsum("nq,nq->n", first[:, 0], rows[:, 0])), 1.0, atol=1e-10)


def test_smooth_features_of_each_kind():
    X = np.random.default_rng(9).uniform(-1, 1, (40, 2))
    features = np.random.default_rng(10).random((40, 3))
    assert Selection(5, 1.0, False, _jacobian).smooth_features(X, features, None) is None
    dependent = StateDependent(5, 1.0, False, None)
    assert dependent.smooth_features(X, features, None) is features
    # the constant kind fits its own RBFs with a child of rng: the parent's draws are kept
    rng = np.random.default_rng(11)
    smooth = StateIndependent(5, 1.0, False, None).smooth_features(X, features, rng)
    assert smooth.shape == (40, 5)
    assert_allclose(smooth.sum(axis=1), 1.0)
    assert rng.integers(1 << 30) == np.random.default_rng(11).integers(1 << 30)


@pytest.mark.parametrize("estimator", [ConstraintModel, ClosedFormConstraint])
def test_selection_constraint_matrix_is_lambda_times_jacobian(estimator):
    arm = ThreeLinkArm()
    data = make_arm("xz", n_trajectories=4, random_state=0)
    model = estimator("selection", jacobian=arm.jacobian, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    expected = np.einsum("st,ntq->nsq", model.selection_, arm.jacobian(data.X[:5]))
    assert_allclose(model.predict_constraint(data.X[:5]), expected, rtol=1e-12, atol=1e-14)
