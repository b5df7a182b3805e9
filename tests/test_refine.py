"""The refinement of a learnt constraint by the observations (cclearn._refine)."""

import copy

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import ConstraintModel, NullSpaceComponent, ProjectionLearner
from cclearn._refine import (
    RANK_SHARE,
    _angle_problem,
    _projected_actions,
    held_out_error,
    non_smooth_shares,
    rank_by_refinement,
    rbf_smooth_functions,
    refine_constraint,
)
from cclearn.experiments._common import projection_errors, trial_seeds
from cclearn.experiments.toy import toy_trial
from cclearn.systems import ThreeLinkArm, make_arm, make_point_on_surface, make_toy


def _arm_problem(kind, n_basis):
    data = make_arm("xz", 6, random_state=0)
    step1 = NullSpaceComponent(20, random_state=0).fit(data.X, data.U)
    U_ts, U_ns = step1.decompose(data.X, data.U)
    model = ConstraintModel(kind, n_basis, random_state=0).fit(data.X, U_ns, U_ts)
    spectral, k = step1._smooth_coordinates(data.X)
    return data, model, spectral.left[:, :k]


@pytest.mark.parametrize("removal", [0.0, 0.3])
@pytest.mark.parametrize(
    "kind, n_basis", [("state_dependent", 5), ("state_independent", 1), ("vector_field", 5)]
)
def test_analytic_jacobian_and_system_match_finite_differences(kind, n_basis, removal):
    data, model, smooth = _arm_problem(kind, n_basis)
    evaluate, system, features, start = _angle_problem(model, data.X, data.U, smooth, removal)
    theta = start + 0.05 * np.random.default_rng(0).standard_normal(start.shape)
    evaluated = evaluate(theta)
    n, q = data.U.shape
    assert evaluated.residuals.shape == (n, 2 * q if removal else q)
    g_v = evaluated.g[:, :q]
    if removal:  # the removal block's factors are −√μ times those of v
        assert_allclose(evaluated.g[:, q:], -np.sqrt(removal) * g_v)
    raw = np.einsum("nqp,nm->nqpm", g_v, features).reshape(n, q, -1)
    # J = (I − Z Zᵀ) J_v, applied to every action column (and −√μ J_v below it)
    dense = raw - np.einsum("nk,kqp->nqp", smooth, np.einsum("nk,nqp->kqp", smooth, raw))
    if removal:
        dense = np.concatenate([dense, -np.sqrt(removal) * raw], axis=1)
    dense = dense.reshape(evaluated.residuals.size, -1)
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


def _removal_objective(model, X, U, smooth, removal):
    projected = _projected_actions(model, X, U)
    unexplained = np.sum((projected - smooth @ (smooth.T @ projected)) ** 2)
    return (unexplained + removal * np.sum((U - projected) ** 2)) / np.sum(U**2)


@pytest.mark.parametrize("kind, n_basis", [("state_dependent", 5), ("vector_field", 5)])
def test_refinement_with_removal_lowers_its_objective_and_reports_E(kind, n_basis):
    data, model, smooth = _arm_problem(kind, n_basis)
    before = _removal_objective(model, data.X, data.U, smooth, 0.05)
    start_E = _removal_objective(model, data.X, data.U, smooth, 0.0)
    result = refine_constraint(model, data.X, data.U, smooth, removal=0.05)
    assert _removal_objective(model, data.X, data.U, smooth, 0.05) <= before
    # the costs it reports are E alone, before and after
    assert_allclose(result.cost_before, start_E, rtol=1e-10)
    assert_allclose(result.cost_after, _removal_objective(model, data.X, data.U, smooth, 0.0))


def test_selection_refinement_with_removal_lowers_its_objective():
    arm = ThreeLinkArm()
    train = make_arm("xz", 10, random_state=1)
    step1 = NullSpaceComponent(30, random_state=0).fit(train.X, train.U)
    U_ts, U_ns = step1.decompose(train.X, train.U)
    selection = ConstraintModel("selection", jacobian=arm.jacobian, random_state=0)
    selection.fit(train.X, U_ns, U_ts)
    spectral, k = step1._smooth_coordinates(train.X)
    smooth = spectral.left[:, :k]
    before = _removal_objective(selection, train.X, train.U, smooth, 0.05)
    refine_constraint(selection, train.X, train.U, smooth, removal=0.05)
    assert _removal_objective(selection, train.X, train.U, smooth, 0.05) <= before + 1e-15


def test_the_removal_term_keeps_the_true_row_of_the_sphere():
    """On a sphere in R⁴ from 30 trajectories E cannot see the refined row take out
    null-space motion too, so the plain rule's row takes out more than it must, and the
    share of that which is not smooth falls towards or below RANK_SHARE (0.2–1.1 % on seeds
    0–2, ``benchmarks/sphere_tilted_row.py``). Weighing the motion taken out keeps the row
    that takes out the least, and the row kept is then refined on E alone.

    Whether the plain rule then drops the row depends on the machine's last bits. With
    NumPy 2 its row takes out 28 % of Σ‖u‖² at 0.8 % not smooth, and S = 0
    (``python benchmarks/sphere_tilted_row.py --seeds 1``, the same fits). With the minimum
    versions on an AMD EPYC this fit's row came out just above RANK_SHARE, and S = 1. The
    test checks what holds on both: the weighed row takes out less, and more of it is not
    smooth."""
    data = make_point_on_surface(30, 4, "sphere", random_state=0)
    test = make_point_on_surface(30, 4, "sphere", random_state=1000)
    step1 = NullSpaceComponent(16, linear_features=True, task_weight="auto", random_state=0)
    U_ns = step1.fit(data.X, data.U).predict(data.X)
    full = ConstraintModel("vector_field", 1, linear_features=True, n_constraints=3)
    full.set_params(random_state=0).fit(data.X, U_ns, data.U - U_ns)
    smooth = rbf_smooth_functions(data.X, 200, True, 0)
    plain, plain_result = rank_by_refinement(copy.deepcopy(full), data.X, data.U, smooth)
    kept, result = rank_by_refinement(full, data.X, data.U, smooth, removal=0.01)
    plain_shares = non_smooth_shares(plain_result.rank_costs, plain_result.rank_energies)
    shares = non_smooth_shares(result.rank_costs, result.rank_energies)
    # the plain row takes out more motion (P(1) lower), less of it not smooth
    assert plain_result.rank_energies[1] < result.rank_energies[1]
    assert plain_shares[0] < 0.5 * shares[0]
    assert kept.n_constraints_ == 1
    assert shares[0] > 2 * RANK_SHARE and shares[1] < RANK_SHARE
    assert projection_errors(kept.predict_projection(test.X), test)["nppe"] < 0.1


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


def test_held_out_error_matches_a_least_squares_fit_per_block():
    rng = np.random.default_rng(0)
    smooth = np.linalg.qr(rng.standard_normal((23, 5)))[0]
    Y = rng.standard_normal((23, 2))
    expected = 0.0
    edges = np.linspace(0, 23, 5).astype(int)  # contiguous blocks, as in step 1
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        block = np.arange(lo, hi)
        train = np.setdiff1d(np.arange(23), block)
        coefficients = np.linalg.lstsq(smooth[train], Y[train], rcond=None)[0]
        expected += np.sum((Y[block] - smooth[block] @ coefficients) ** 2)
    assert_allclose(held_out_error(smooth, Y, 4), expected, rtol=1e-10)


def test_refinement_uses_the_candidate_basis_that_best_predicts_the_projected_actions():
    data = make_toy(150, "sinusoidal", random_state=5)
    model = ProjectionLearner(
        "state_independent", (16, 36), width_scale=(0.5, 1.0), random_state=0
    ).fit(data.X, data.U)
    costs = model.refinement_["basis_costs"]
    step1 = model.null_space_
    assert len(costs) == len(step1.candidates_) == 4
    chosen = step1.candidates_.index((step1.n_basis_, step1.width_scale_))
    assert chosen == int(np.argmin(costs))
    assert model.refinement_["basis"] == [step1.n_basis_, step1.width_scale_]
    # step 1 now is that candidate's fit, with the refined ũ_ns as weights
    assert step1.weights_.shape == (2, step1.basis_.n_features)
    assert step1.basis_.n_basis == step1.n_basis_
    # a single basis: no choice
    single = ProjectionLearner("state_independent", 16, random_state=0).fit(data.X, data.U)
    assert single.refinement_["basis_costs"] is None


def test_sinusoidal_toy_trial_with_a_basis_too_coarse_for_the_refinement():
    """Table 1's trial 39: step 1's held-out cost of eq. (5) picks 25 RBFs at width 0.5,
    which leave 0.3% of Σ‖u‖² of Nu unexplained; refined with them, the constraint ended
    2.9° off (NPPE 4.2e-3). Refined with the basis that best predicts Ñu on held-out
    rows, it is learnt like the other trials."""
    result = toy_trial(trial_seeds(0, 50)[39], "sinusoidal", variant="selected")
    assert result["nppe"] < 1e-4
