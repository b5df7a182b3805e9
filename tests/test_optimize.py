"""The structured Levenberg–Marquardt solver against SciPy's MINPACK solver."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import least_squares

from cclearn._basis import RadialBasis
from cclearn._null_space import null_space_residuals
from cclearn._optimize import (
    StructuredResiduals,
    _DampedSystem,
    gauss_newton_system,
    kronecker_gram,
    minimise,
)


def _problem(seed=0, n=60, q=2, m=5):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    basis = RadialBasis(m).fit(X, rng)
    features = basis.transform(X)
    U = rng.standard_normal((n, q))
    return features, U, rng


def _dense_jacobian(evaluated, features):
    g = evaluated.g
    return np.einsum("nkp,nm->nkpm", g, features).reshape(g.shape[0] * g.shape[1], -1)


def test_gauss_newton_system_equals_dense_products():
    features, U, rng = _problem()
    weights = rng.standard_normal((2, features.shape[1]))
    evaluated = null_space_residuals(weights, features, U)
    hessian, gradient = gauss_newton_system(evaluated, features)
    J = _dense_jacobian(evaluated, features)
    assert_allclose(hessian, J.T @ J, rtol=1e-12, atol=1e-12)
    assert_allclose(gradient, J.T @ evaluated.residuals.ravel(), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n_residuals, n_outputs", [(1, 1), (3, 4), (2, 3)])
def test_kronecker_gram_equals_the_dense_product(n_residuals, n_outputs, monkeypatch):
    """JᵀJ from the blocks Fᵀ diag(G_ab) F equals the dense product of the rows of J, also
    when the samples are taken in several blocks."""
    rng = np.random.default_rng(n_residuals)
    features = rng.random((70, 6))
    g = rng.standard_normal((70, n_residuals, n_outputs))
    J = _dense_jacobian(StructuredResiduals(np.zeros((70, n_residuals)), g), features)
    dense = J.T @ J
    gram = kronecker_gram(g, features)
    assert_allclose(gram, dense, rtol=1e-10, atol=1e-10 * np.abs(dense).max())
    assert np.array_equal(gram, gram.T)
    monkeypatch.setattr("cclearn._optimize._CACHE_ENTRIES", 100)  # blocks of a few samples
    assert_allclose(kronecker_gram(g, features), gram, rtol=1e-12, atol=1e-12)


def test_damped_step_falls_back_to_the_last_lambda_that_factorised():
    """H̃ slightly indefinite (as rounding leaves a rank-deficient JᵀJ) and a radius that
    asks for λ → 0: the search alternates between λ = 2e-12, which does not factorise,
    and 4e-12, which does, and its last trial fails. The step of 4e-12 is returned
    (before: no step, and the fit stopped with "no_descent")."""
    system = _DampedSystem(np.diag([1.0, -3e-12]), np.array([0.0, 1.0]))
    step, lam = system.step(radius=1e30, damping=4e-12)
    assert lam == 4e-12
    assert_allclose(step, [0.0, -1.0 / (4e-12 - 3e-12)], rtol=1e-3)
    assert system._solve(2e-12) is None  # the λ it tried last


def test_null_space_jacobian_matches_finite_differences():
    features, U, rng = _problem(1)
    weights = rng.standard_normal((2, features.shape[1]))
    J = _dense_jacobian(null_space_residuals(weights, features, U), features)
    h = 1e-6
    numeric = np.empty_like(J)
    for j in range(weights.size):
        step = np.zeros(weights.size)
        step[j] = h
        plus = null_space_residuals(weights + step.reshape(weights.shape), features, U)
        minus = null_space_residuals(weights - step.reshape(weights.shape), features, U)
        numeric[:, j] = (plus.residuals - minus.residuals).ravel() / (2 * h)
    assert_allclose(J, numeric, atol=1e-6)


def test_reaches_the_same_minimum_as_minpack():
    """A nonlinear fit small enough for MINPACK: both reach the same cost."""
    features, U, rng = _problem(2, n=80)
    target = np.tanh(features @ rng.standard_normal((features.shape[1], 2)))

    def evaluate(weights):
        value = features @ weights.T
        residuals = np.tanh(value) - target
        g = np.zeros((len(value), 2, 2))
        g[:, 0, 0] = 1 - np.tanh(value[:, 0]) ** 2
        g[:, 1, 1] = 1 - np.tanh(value[:, 1]) ** 2
        return StructuredResiduals(residuals, g)

    start = 0.1 * rng.standard_normal((2, features.shape[1]))
    result = minimise(evaluate, features, start, max_iter=200)
    cost = result.cost
    assert result.reason in ("ftol", "xtol", "cost_floor", "no_descent")
    assert 0 < result.n_iter < 200
    reference = least_squares(
        lambda w: evaluate(w.reshape(start.shape)).residuals.ravel(),
        start.ravel(),
        jac=lambda w: _dense_jacobian(evaluate(w.reshape(start.shape)), features),
        method="lm",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    assert cost <= 2 * reference.cost + 1e-20  # reference.cost is ½ Σ r²
    assert cost < 1e-16


def test_cost_floor_stops_early():
    features, U, rng = _problem(3)

    def evaluate(weights):
        residuals = features @ weights.T - U
        g = np.broadcast_to(np.eye(2), (len(U), 2, 2)).copy()
        return StructuredResiduals(residuals, g)

    start = np.zeros((2, features.shape[1]))
    result = minimise(evaluate, features, start, cost_floor=np.inf)
    assert result.cost == float(np.sum(U**2))
    assert (result.n_iter, result.reason) == (0, "cost_floor")


def test_step1_reaches_minpack_costs_from_the_same_starts():
    """Eq. (5) on a small arm problem in the spectral coordinates step 1 uses, at three
    ranks, from the regression start and three random ones: with the same budget of 100
    iterations (MINPACK: evaluations), our final cost is at most MINPACK's in the median
    and in most cases. The problem has many minima, so single starts may end in different
    ones either way (``benchmarks/step1_solvers.py`` measures the real sizes)."""
    from cclearn._null_space import _Spectral
    from cclearn.systems import make_arm

    data = make_arm("xtheta", 10, random_state=1)
    rng = np.random.default_rng(4)
    features = RadialBasis(20).fit(data.X, rng).transform(data.X)
    spectral = _Spectral(features)
    U = data.U
    scale = np.sqrt(np.mean(U**2, axis=0))[:, None]
    ratios = []
    for rcond in (1e-2, 1e-4, 1e-6):
        k = spectral.rank(rcond)
        Z = spectral.left[:, :k]

        def residuals(c, Z=Z, k=k):
            return null_space_residuals(c.reshape(3, k), Z, U).residuals.ravel()

        def jacobian(c, Z=Z, k=k):
            return _dense_jacobian(null_space_residuals(c.reshape(3, k), Z, U), Z)

        starts = [U.T @ Z] + [
            spectral.from_weights(scale * rng.standard_normal((3, 20)), k) for _ in range(3)
        ]
        for start in starts:
            ours = minimise(
                lambda c, Z=Z: null_space_residuals(c, Z, U),
                Z,
                start,
                max_iter=100,
                ftol=1e-12,
                xtol=1e-12,
            )
            reference = least_squares(
                residuals,
                start.ravel(),
                jac=jacobian,
                method="lm",
                max_nfev=100,
                ftol=1e-12,
                xtol=1e-12,
                gtol=1e-12,
            )
            ratios.append(ours.cost / max(2 * reference.cost, 1e-300))
    ratios = np.array(ratios)
    assert np.median(ratios) <= 1.0
    assert np.mean(ratios <= 1.01) >= 2 / 3


def _two_basin_problem(seed=5, n=400):
    """y = sin(a x) + b + noise on x ∈ [0, 3], weights (a, b): a local minimum near a = 0.9
    and the global one near the true a = 3."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 3.0, n)
    y = np.sin(3.0 * x) + 0.2 + 0.05 * rng.standard_normal(n)

    def problem(start, rows):
        xs, ys = x[rows], y[rows]

        def evaluate(weights):
            a, b = weights[:, 0]
            g = np.stack([xs * np.cos(a * xs), np.ones_like(xs)], axis=1)[:, None, :]
            return StructuredResiduals((np.sin(a * xs) + b - ys)[:, None], g)

        return evaluate, np.ones((len(xs), 1)), np.array(start, dtype=float).reshape(2, 1)

    return problem, x, y


def test_screen_and_refine_picks_the_better_basin_and_matches_least_squares():
    from cclearn._optimize import screen_and_refine

    problem, x, y = _two_basin_problem()
    starts = [(0.8, 0.0), (2.7, 0.0), (-0.5, 0.0)]
    screened = screen_and_refine(
        starts,
        problem,
        len(x),
        np.random.default_rng(0),
        screen_iter=5,
        refine_iter=50,
        subset_size=100,
    )
    assert screened.index == 1
    assert_allclose(screened.result.weights[:, 0], [3.0, 0.2], atol=0.05)
    # the refinement, from the screened weights, is at least as good as MINPACK's fit on
    # all rows from the same chosen start
    reference = least_squares(
        lambda w: np.sin(w[0] * x) + w[1] - y, np.array(starts[1]), method="lm"
    )
    assert screened.result.cost <= 2 * reference.cost * (1 + 1e-9)
    # every start alone: the chosen basin is the best one
    costs = [minimise(*problem(start, slice(None)), max_iter=100).cost for start in starts]
    assert screened.result.cost <= min(costs) * (1 + 1e-9)
    assert min(costs[0], costs[2]) > 2 * costs[1]


def test_screen_and_refine_counts_iterations_and_honours_the_choice():
    from cclearn._optimize import screen_and_refine

    problem, x, _ = _two_basin_problem(n=60)
    seen = []

    def first(results):
        seen.extend(results)
        return 0

    screened = screen_and_refine(
        [(0.8, 0.0), (2.7, 0.0)],
        problem,
        len(x),
        None,
        screen_iter=3,
        refine_iter=4,
        subset_size=None,
        choose=first,
    )
    assert screened.index == 0 and len(seen) == 2
    assert all(r.n_iter <= 3 for r in seen)
    assert screened.n_iter == sum(r.n_iter for r in seen) + screened.result.n_iter
    assert screened.result.n_iter <= 4


def test_screening_subset_draws_only_when_needed():
    from cclearn._optimize import screening_subset

    rng = np.random.default_rng(1)
    assert_allclose(screening_subset(50, rng, 50), np.arange(50))
    # nothing was drawn: the generator continues like a fresh one
    assert rng.integers(1 << 30) == np.random.default_rng(1).integers(1 << 30)
    rows = screening_subset(1000, np.random.default_rng(2), 100)
    assert len(rows) == 100 and len(np.unique(rows)) == 100
    assert np.all(np.diff(rows) > 0) and rows.max() < 1000
