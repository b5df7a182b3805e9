"""The refinement of a learnt constraint by the observations (cclearn._refine)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import ConstraintModel, NullSpaceComponent, ProjectionLearner
from cclearn._refine import _angle_problem, refine_constraint
from cclearn.experiments._common import projection_errors
from cclearn.systems import ThreeLinkArm, make_arm, make_toy


def _arm_problem(kind, n_basis):
    data = make_arm("xz", 6, random_state=0)
    step1 = NullSpaceComponent(20, random_state=0).fit(data.X, data.U)
    U_ts, U_ns = step1.decompose(data.X, data.U)
    model = ConstraintModel(kind, n_basis, random_state=0).fit(data.X, U_ns, U_ts)
    spectral, k = step1._smooth_coordinates(data.X)
    return data, model, spectral.left[:, :k]


@pytest.mark.parametrize("kind, n_basis", [("state_dependent", 5), ("state_independent", 1)])
def test_analytic_jacobian_and_system_match_finite_differences(kind, n_basis):
    data, model, smooth = _arm_problem(kind, n_basis)
    evaluate, system, features, start = _angle_problem(model, data.X, data.U, smooth)
    theta = start + 0.05 * np.random.default_rng(0).standard_normal(start.shape)
    evaluated = evaluate(theta)
    n, q = data.U.shape
    raw = np.einsum("nqp,nm->nqpm", evaluated.g, features).reshape(n, q, -1)
    # J = (I − Z Zᵀ) J_v, applied to every action column
    dense = raw - np.einsum("nk,kqp->nqp", smooth, np.einsum("nk,nqp->kqp", smooth, raw))
    dense = dense.reshape(n * q, -1)
    numeric = np.empty_like(dense)
    h = 1e-6
    for j in range(theta.size):
        step = np.zeros(theta.size)
        step[j] = h
        step = step.reshape(theta.shape)
        plus = evaluate(theta + step).residuals.ravel()
        minus = evaluate(theta - step).residuals.ravel()
        numeric[:, j] = (plus - minus) / (2 * h)
    assert_allclose(dense, numeric, atol=1e-7 * np.abs(numeric).max())
    hessian, gradient = system(evaluated)
    assert_allclose(hessian, dense.T @ dense, atol=1e-9 * np.abs(hessian).max())
    assert_allclose(gradient, dense.T @ evaluated.residuals.ravel(), atol=1e-10)


def test_refined_constraint_is_never_worse_on_its_objective():
    data, model, smooth = _arm_problem("state_dependent", 5)
    result = refine_constraint(model, data.X, data.U, smooth)
    assert result.cost_after <= result.cost_before
    assert result.coefficients.shape == (3, smooth.shape[1])


def test_refinement_recovers_learn_lambda_far_below_the_paper():
    """Learn Λ on the arm: the refinement uses u itself (N u = u_ns exactly), so Λ comes
    out far better than from the step-1 estimate (the paper: NPPE 3e-3 on xz)."""
    arm = ThreeLinkArm()
    train = make_arm("xz", 30, random_state=1)
    test = make_arm("xz", 30, random_state=2)
    step1 = NullSpaceComponent(60, random_state=0).fit(train.X, train.U)
    U_ts, U_ns = step1.decompose(train.X, train.U)
    selection = ConstraintModel("selection", jacobian=arm.jacobian, random_state=0)
    selection.fit(train.X, U_ns, U_ts)
    before = projection_errors(selection.predict_projection(test.X), test)["nppe"]
    spectral, k = step1._smooth_coordinates(train.X)
    refine_constraint(selection, train.X, train.U, spectral.left[:, :k])
    after = projection_errors(selection.predict_projection(test.X), test)["nppe"]
    assert after < 1e-4
    assert after < before


def test_projection_learner_refines_by_default_and_not_when_asked():
    data = make_toy(150, "limit_cycle", random_state=3)
    refined = ProjectionLearner("state_independent", 16, random_state=0).fit(data.X, data.U)
    plain = ProjectionLearner("state_independent", 16, refine=False, random_state=0)
    plain.fit(data.X, data.U)
    assert refined.refinement_["cost_after"] <= refined.refinement_["cost_before"]
    assert plain.refinement_ is None
    # refining the plain model afterwards gives the refined one
    plain.refine_fit(data.X, data.U)
    assert_allclose(plain.predict_projection(data.X), refined.predict_projection(data.X))


def test_refine_option_is_checked():
    data = make_toy(60, "limit_cycle", random_state=0)
    with pytest.raises(ValueError, match="refine must be"):
        ProjectionLearner("state_independent", 6, refine="yes").fit(data.X, data.U)
    with pytest.raises(ValueError, match="refine=True needs"):
        ProjectionLearner("state_independent", 6, method="closed_form", refine=True).fit(
            data.X, data.U
        )
