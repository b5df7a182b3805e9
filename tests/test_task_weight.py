"""Step 1's least-task-energy term (``NullSpaceComponent(task_weight=τ)``)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import NullSpaceComponent
from cclearn._null_space import (
    AUTO_TASK_WEIGHTS,
    _step1_problem,
    _TaskEnergy,
    choose_task_weight,
    null_space_residuals,
)
from cclearn._optimize import gauss_newton_system
from cclearn.systems import make_toy


def _problem(seed=0, n=40, k=6, q=3):
    rng = np.random.default_rng(seed)
    Z = rng.standard_normal((n, k))  # not orthonormal: the QR in _TaskEnergy must cope
    U = rng.standard_normal((n, q))
    C = rng.standard_normal((q, k))
    return Z, U, C


def test_extra_rows_add_the_task_energy_up_to_a_constant():
    Z, U, C = _problem()
    tau = 0.3
    evaluate, features = _step1_problem(Z, U, tau)
    cost = np.sum(evaluate(C).residuals ** 2)
    eq5 = np.sum(null_space_residuals(C, Z, U).residuals ** 2)
    basis = np.linalg.qr(Z)[0]
    constant = tau * np.sum((U - basis @ (basis.T @ U)) ** 2)
    expected = eq5 + tau * np.sum((U - Z @ C.T) ** 2) - constant
    assert_allclose(cost, expected, rtol=1e-12)
    assert features.shape == (len(Z) + Z.shape[1] * U.shape[1], Z.shape[1])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_of_the_penalised_problem_matches_finite_differences(seed):
    Z, U, C = _problem(seed)
    evaluate, features = _step1_problem(Z, U, 0.05)
    _, gradient = gauss_newton_system(evaluate(C), features)  # Jᵀr = ½ ∇ Σ r²
    step = 1e-6
    numeric = np.zeros(C.size)
    for i in range(C.size):
        e = np.zeros(C.size)
        e[i] = step
        up = np.sum(evaluate(C + e.reshape(C.shape)).residuals ** 2)
        down = np.sum(evaluate(C - e.reshape(C.shape)).residuals ** 2)
        numeric[i] = (up - down) / (4 * step)
    assert_allclose(gradient, numeric, rtol=1e-5, atol=1e-7)


def test_gauss_newton_matrix_of_the_extra_rows_is_tau_times_the_gram_matrix():
    Z, U, C = _problem(3)
    tau = 0.7
    extra = _TaskEnergy(Z, U, tau)
    rows = type("R", (), {})()
    rows.residuals, rows.g = extra.residuals(C), extra.g
    hessian, _ = gauss_newton_system(rows, extra.features)
    # ∂/∂C of √τ (u − C z): JᵀJ = τ I_q ⊗ ZᵀZ in the (p, m) ordering of the weights
    assert_allclose(hessian, tau * np.kron(np.eye(U.shape[1]), Z.T @ Z), atol=1e-10)


def test_zero_weight_is_the_papers_objective_bit_for_bit():
    data = make_toy(150, "limit_cycle", random_state=0)
    plain = NullSpaceComponent(16, random_state=0).fit(data.X, data.U)
    zero = NullSpaceComponent(16, task_weight=0.0, random_state=0).fit(data.X, data.U)
    assert np.array_equal(plain.weights_, zero.weights_)


def test_weight_changes_the_fit_and_keeps_it_close_on_a_one_dimensional_null_space():
    data = make_toy(150, "limit_cycle", random_state=0)
    test = make_toy(150, "limit_cycle", theta=data.info["theta"], random_state=1)
    plain = NullSpaceComponent(16, random_state=0).fit(data.X, data.U)
    weighted = NullSpaceComponent(16, task_weight=1e-5, random_state=0).fit(data.X, data.U)
    assert not np.array_equal(plain.weights_, weighted.weights_)
    error = np.sum((weighted.predict(test.X) - test.U_ns) ** 2) / np.sum(test.U_ns**2)
    assert error < 0.05


def test_negative_weight_is_rejected():
    data = make_toy(40, "linear", random_state=0)
    with pytest.raises(ValueError, match="task_weight"):
        NullSpaceComponent(6, task_weight=-1.0).fit(data.X, data.U)


@pytest.mark.parametrize("seed", [1, 2])
def test_weight_recovers_the_null_space_motion_of_a_seven_joint_arm_under_one_constraint(seed):
    """Six free directions: eq. (5) alone is zero on every projection of u_ns onto part of
    the null space. Measured at this size (30 trajectories, 50 RBFs): without the term,
    step 1's error relative to u_ns is 0.17 (seed 1) and 0.79 (seed 2); with τ = 1e-5,
    0.08 and 0.07."""
    from cclearn.systems.seven_dof import make_seven_dof

    train = make_seven_dof("normal", 30, random_state=seed)
    test = make_seven_dof("normal", 30, random_state=seed + 1000)
    model = NullSpaceComponent(50, task_weight=1e-5, random_state=seed).fit(train.X, train.U)
    error = np.sum((model.predict(test.X) - test.U_ns) ** 2) / np.sum(test.U_ns**2)
    assert error < 0.2


def test_auto_keeps_the_fit_the_choice_rule_names_and_records_the_weight():
    from cclearn.systems.seven_dof import make_seven_dof

    train = make_seven_dof("normal", 30, random_state=2)
    grid = AUTO_TASK_WEIGHTS
    fits = {
        w: NullSpaceComponent(50, task_weight=w, random_state=2).fit(train.X, train.U)
        for w in (*grid, "auto")
    }
    auto = fits["auto"]
    energies = [np.sum(fits[w].predict(train.X) ** 2) for w in grid]
    costs = [fits[w].validation_cost_ for w in grid]
    expected = grid[choose_task_weight(costs, energies)]
    assert auto.task_weight_ == expected
    assert np.array_equal(auto.weights_, fits[expected].weights_)
    assert fits[0.0].task_weight_ == 0.0
    assert auto.n_iter_ == sum(fits[w].n_iter_ for w in grid)
    # the rule's inputs are kept: the same costs and energies, and one entry for one weight
    assert_allclose(auto.task_weight_costs_, costs)
    assert_allclose(auto.task_weight_energies_, energies)
    assert auto.task_weight_costs_.shape == auto.task_weight_energies_.shape == (3,)
    assert fits[1e-5].task_weight_costs_.shape == (1,)


@pytest.mark.parametrize(
    ("costs", "energies", "expected"),
    [
        ([1.0, 1.0, 1.0], [0.10, 0.92, 1.00], 1),  # 1e-5 within 10 % of the largest: kept
        ([1.0, 1.0, 1.0], [0.10, 0.50, 1.00], 2),  # both smaller weights shrank
        ([1.0, 1.0, 1.0], [0.91, 0.97, 1.00], 0),  # no shrinkage: the paper's objective
        ([1.0, 1.0, 40.0], [0.80, 0.95, 2.00], 1),  # the last follows u: its cost excludes it
        ([30.0, 1.0, 2.0], [1.00, 0.50, 0.60], 2),  # the first is excluded by its cost
        # a collapsed fit's tiny raw cost does not rule out the rest (per unit of energy)
        ([1e-3, 1e-2, 2e-2], [1e-6, 0.50, 1.00], 2),
    ],
)
def test_choose_task_weight_takes_the_smallest_weight_that_has_not_shrunk(
    costs, energies, expected
):
    assert choose_task_weight(costs, energies) == expected


def test_bad_task_weight_string_is_rejected():
    data = make_toy(40, "linear", random_state=0)
    with pytest.raises(ValueError, match="task_weight"):
        NullSpaceComponent(6, task_weight="large").fit(data.X, data.U)


def test_projection_learner_passes_the_task_weight_to_step_1():
    from cclearn import ProjectionLearner

    data = make_toy(60, "limit_cycle", random_state=0)
    model = ProjectionLearner("state_independent", 8, task_weight=1e-5, random_state=0)
    model.fit(data.X, data.U)
    assert model.null_space_.task_weight == 1e-5 and model.null_space_.task_weight_ == 1e-5
    given = ProjectionLearner(null_space=NullSpaceComponent(8), task_weight="auto")
    with pytest.raises(ValueError, match="null_space__task_weight"):
        given.fit(data.X, data.U)


def test_subsampled_paths_polish_only_the_chosen_fit(monkeypatch):
    """Above PATH_SAMPLES rows per fold the paths see subsamples and the mean model is
    polished on every row; "auto" chooses on the unpolished models and polishes only the
    one it keeps, which is then bit for bit the fit with that weight alone."""
    import cclearn._null_space as null_space
    from cclearn.systems.seven_dof import make_seven_dof

    monkeypatch.setattr(null_space, "PATH_SAMPLES", 400)
    monkeypatch.setattr(null_space, "VALIDATION_SAMPLES", 200)
    train = make_seven_dof("normal", 12, random_state=3)  # 600 rows, 480 per fold's paths
    auto = NullSpaceComponent(20, task_weight="auto", random_state=3).fit(train.X, train.U)
    alone = NullSpaceComponent(20, task_weight=auto.task_weight_, random_state=3)
    alone.fit(train.X, train.U)
    assert ", " in alone.stop_reason_  # the polish's reason is appended
    assert np.array_equal(auto.weights_, alone.weights_)
    assert auto.stop_reason_ == alone.stop_reason_
    features = alone.basis_.transform(train.X)
    assert alone.cost_ == pytest.approx(
        np.sum(null_space_residuals(alone.weights_, features, train.U).residuals ** 2)
    )
