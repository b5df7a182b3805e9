"""Unit vectors, frames and the derivatives of constraint vectors (finite differences)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose

from cclearn._directions import chart_towards, complement_basis, framed_direction, orthogonalise
from cclearn._hypersphere import angles_from_vector, unit_vector, unit_vector_jacobian
from cclearn._objectives import vector_residuals

angles = st.integers(2, 7).flatmap(
    lambda d: arrays(np.float64, (5, d - 1), elements=st.floats(-6, 6, allow_nan=False))
)


@settings(max_examples=60, deadline=None)
@given(angles)
def test_unit_vector_has_unit_norm(theta):
    assert_allclose(np.linalg.norm(unit_vector(theta), axis=1), 1.0, rtol=0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 7), st.integers(0, 2**31 - 1))
def test_angles_round_trip(d, seed):
    vectors = np.random.default_rng(seed).standard_normal((6, d))
    recovered = unit_vector(angles_from_vector(vectors))
    expected = vectors / np.linalg.norm(vectors, axis=1, keepdims=True)
    assert_allclose(recovered, expected, atol=1e-12)


def _numeric_jacobian(f, theta, h=1e-6):
    columns = []
    for j in range(theta.shape[1]):
        step = np.zeros_like(theta)
        step[:, j] = h
        columns.append((f(theta + step) - f(theta - step)) / (2 * h))
    return np.stack(columns, axis=-1)


def test_unit_vector_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    for d in range(2, 8):
        theta = rng.uniform(-3, 3, (10, d - 1))
        assert_allclose(
            unit_vector_jacobian(theta), _numeric_jacobian(unit_vector, theta), atol=1e-8
        )


def test_paper_formula_in_three_dimensions():
    t1, t2 = 0.3, 1.1
    expected = [np.cos(t1), np.sin(t1) * np.cos(t2), np.sin(t1) * np.sin(t2)]
    assert_allclose(unit_vector(np.array([[t1, t2]]))[0], expected, atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 6), st.integers(0, 2**31 - 1))
def test_chart_maps_last_axis_to_direction(d, seed):
    direction = np.random.default_rng(seed).standard_normal(d)
    chart = chart_towards(direction)
    assert_allclose(chart @ chart.T, np.eye(d), atol=1e-12)
    assert_allclose(chart[:, -1], direction / np.linalg.norm(direction), atol=1e-12)


def _random_rows(rng, n, s, q):
    rows = np.linalg.qr(rng.standard_normal((n, q, q)))[0][:, :, :s]
    return np.swapaxes(rows, 1, 2)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 6), st.integers(0, 2**31 - 1))
def test_framed_vectors_are_unit_and_orthogonal_to_previous(q, seed):
    rng = np.random.default_rng(seed)
    s_prev = int(rng.integers(0, q))
    # earlier rows that vary a little from sample to sample, as learnt ones do
    base = np.linalg.qr(rng.standard_normal((q, q)))[0]
    wobble = base[None] + 0.1 * rng.standard_normal((8, q, q))
    previous = np.swapaxes(np.linalg.qr(wobble)[0][:, :, :s_prev], 1, 2)
    k = q - s_prev
    # the frame spans the directions left free on average (as in ConstraintModel)
    rotation = np.linalg.qr(rng.standard_normal((k, k)))[0]
    frame = base[:, s_prev:] @ rotation
    basis = complement_basis(previous, frame)
    alpha = framed_direction(rng.uniform(-3, 3, (8, k - 1)), basis).alpha
    assert_allclose(np.linalg.norm(alpha, axis=1), 1.0, atol=1e-10)
    assert_allclose(np.einsum("nsq,nq->ns", previous, alpha), 0.0, atol=1e-10)


def test_complement_basis_is_rotation_equivariant():
    rng = np.random.default_rng(1)
    previous = _random_rows(rng, 5, 2, 5)
    frame = np.linalg.qr(rng.standard_normal((5, 5)))[0][:, :3]
    rotation = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    assert_allclose(
        complement_basis(previous, frame @ rotation),
        complement_basis(previous, frame) @ rotation,
        atol=1e-12,
    )


def test_orthogonalise_derivative_matches_finite_differences():
    rng = np.random.default_rng(2)
    previous = _random_rows(rng, 6, 2, 4)
    jac = rng.standard_normal((6, 4, 3))

    def raw(theta):
        return np.einsum("nqd,nd->nq", jac, theta)

    theta = rng.standard_normal((6, 3))
    analytic = orthogonalise(raw(theta), jac, previous).d_alpha
    numeric = _numeric_jacobian(lambda t: orthogonalise(raw(t), None, previous).alpha, theta)
    assert_allclose(analytic, numeric, atol=1e-7)


def test_objective_residual_derivatives_match_finite_differences():
    rng = np.random.default_rng(3)
    n, q = 7, 4
    previous = _random_rows(rng, n, 1, q)
    basis = complement_basis(previous, np.linalg.qr(rng.standard_normal((q, q)))[0][:, :3])
    U_ns, W_ts = rng.standard_normal((n, q)), rng.standard_normal((n, q))
    theta = rng.uniform(0.2, 2.9, (n, 2))
    for objective in ("ns", "ts", "combined"):
        _, g = vector_residuals(framed_direction(theta, basis), U_ns, W_ts, objective)

        def residuals(t, objective=objective):
            direction = framed_direction(t, basis, derivative=False)
            return vector_residuals(direction, U_ns, W_ts, objective)[0]

        assert_allclose(g, _numeric_jacobian(residuals, theta), atol=1e-7)


def test_constraint_vector_derivatives_match_finite_differences():
    """The two ways ConstraintModel builds a vector, differentiated analytically."""
    from cclearn._kinds import charted_direction as _charted_direction

    rng = np.random.default_rng(4)
    n, q = 6, 4
    previous = _random_rows(rng, n, 2, q)
    chart = chart_towards(rng.standard_normal(q))
    theta = rng.uniform(0.3, 2.8, (n, q - 1))
    analytic = _charted_direction(theta, chart, previous, True).d_alpha
    numeric = _numeric_jacobian(
        lambda t: _charted_direction(t, chart, previous, False).alpha, theta
    )
    assert_allclose(analytic, numeric, atol=1e-7)

    # a selection row: λ = B â(θ) in task space, α_n = normalise(N_prev J_nᵀ λ)
    jacobians = rng.standard_normal((n, 3, q))
    rows = np.array([[1.0, 0.0, 0.0]])
    basis = complement_basis(rows[None], np.eye(3)[:, 1:])

    def alpha(t, derivative):
        row = framed_direction(t[:1], basis, derivative=derivative)
        v = np.einsum("ntq,t->nq", jacobians, row.alpha[0])
        dv = np.einsum("ntq,td->nqd", jacobians, row.d_alpha[0]) if derivative else None
        return orthogonalise(v, dv, previous[:, :1])

    angle = np.full((n, 1), 0.7)
    numeric = _numeric_jacobian(lambda t: alpha(t, False).alpha, angle)
    assert_allclose(alpha(angle, True).d_alpha, numeric, atol=1e-7)
