"""Tests for cclearn.systems: ground-truth simulators of the paper's §4.2-4.3."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from cclearn.systems import (
    SELECTION_MATRICES,
    TOY_POLICIES,
    ConstrainedDataset,
    ThreeLinkArm,
    limit_cycle_policy,
    linear_policy,
    make_arm,
    make_toy,
    rollout,
    selection_rows,
    sinusoidal_policy,
)

ATOL = 1e-12


def _true_projection(arm, constraint):
    rows = selection_rows(constraint)

    def projection(q):
        A = np.einsum("sj,njk->nsk", rows, arm.jacobian(q))
        return np.eye(3) - np.linalg.pinv(A) @ A

    return projection


def _finite_difference_jacobian(arm, q, step=1e-6):
    J = np.empty((q.shape[0], 3, 3))
    for j in range(3):
        offset = np.zeros(3)
        offset[j] = step
        forward = arm.forward_kinematics(q + offset)
        backward = arm.forward_kinematics(q - offset)
        J[:, :, j] = (forward - backward) / (2 * step)
    return J


@pytest.fixture(scope="module")
def toy_datasets():
    return {
        policy: make_toy(200, policy, noise=0.05, random_state=i)
        for i, policy in enumerate(TOY_POLICIES)
    }


@pytest.fixture(scope="module")
def arm_datasets():
    return {
        constraint: make_arm(constraint, 20, 50, random_state=i)
        for i, constraint in enumerate(SELECTION_MATRICES)
    }


def _all_datasets(toy_datasets, arm_datasets):
    return list(toy_datasets.values()) + list(arm_datasets.values())


# --- kinematics -----------------------------------------------------------------------


def test_jacobian_matches_central_finite_differences():
    rng = np.random.default_rng(0)
    arm = ThreeLinkArm((0.7, 1.3, 0.4))
    q = rng.uniform(-np.pi, np.pi, size=(300, 3))
    assert_allclose(arm.jacobian(q), _finite_difference_jacobian(arm, q), rtol=0, atol=1e-8)


@settings(max_examples=50, deadline=None)
@given(
    q=st.lists(st.floats(-2 * np.pi, 2 * np.pi), min_size=3, max_size=3),
    lengths=st.lists(st.floats(0.1, 3.0), min_size=3, max_size=3),
)
def test_jacobian_consistent_with_forward_kinematics_for_any_angles(q, lengths):
    arm = ThreeLinkArm(lengths)
    q = np.array([q])
    assert_allclose(arm.jacobian(q), _finite_difference_jacobian(arm, q), rtol=0, atol=1e-7)


@pytest.mark.parametrize(
    ("q", "expected"),
    [
        ((0.0, 0.0, 0.0), (3.0, 0.0, 0.0)),
        ((np.pi / 2, 0.0, 0.0), (0.0, 3.0, np.pi / 2)),
        ((0.0, np.pi / 2, 0.0), (1.0, 2.0, np.pi / 2)),
        ((0.0, np.pi / 2, -np.pi / 2), (2.0, 1.0, 0.0)),
    ],
)
def test_forward_kinematics_hand_computed(q, expected):
    assert_allclose(ThreeLinkArm().forward_kinematics(q), expected, rtol=0, atol=ATOL)


def test_jacobian_hand_computed_at_zero():
    # Stretched along x: joint j moves the tip by (3 - j) upwards, x not at all.
    expected = np.array([[0.0, 0.0, 0.0], [3.0, 2.0, 1.0], [1.0, 1.0, 1.0]])
    assert_allclose(ThreeLinkArm().jacobian(np.zeros(3)), expected, rtol=0, atol=ATOL)


def test_single_state_shapes_mirror_input():
    arm = ThreeLinkArm()
    q = np.array([0.1, 0.2, 0.3])
    assert arm.forward_kinematics(q).shape == (3,)
    assert arm.jacobian(q).shape == (3, 3)
    assert_allclose(arm.jacobian(q), arm.jacobian(q[np.newaxis])[0], rtol=0, atol=0)


def test_kinematics_do_not_modify_input():
    q = np.random.default_rng(1).normal(size=(5, 3))
    original = q.copy()
    arm = ThreeLinkArm()
    arm.forward_kinematics(q)
    arm.jacobian(q)
    assert_array_equal(q, original)


def test_selection_matrices_and_rows_as_in_paper():
    assert_array_equal(SELECTION_MATRICES["xz"], [[1, 0, 0], [0, 1, 0], [0, 0, 0]])
    assert_array_equal(SELECTION_MATRICES["xtheta"], [[1, 0, 0], [0, 0, 0], [0, 0, 1]])
    assert_array_equal(SELECTION_MATRICES["ztheta"], [[0, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert_array_equal(selection_rows("xtheta"), [[1, 0, 0], [0, 0, 1]])
    assert_array_equal(selection_rows(SELECTION_MATRICES["ztheta"]), [[0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError):
        SELECTION_MATRICES["xz"][0, 0] = 5.0


def test_reachability_hand_cases():
    arm = ThreeLinkArm()
    targets = np.array([[2.0, 2.0, 0.0], [2.5, 2.0, 0.0], [2.9, 0.0, 0.0], [0.0, 3.5, np.pi]])
    # (x, z): distances 2.83, 3.20, 2.90, 3.50 against the reach l1 + l2 + l3 = 3.
    assert_array_equal(arm.is_reachable(targets, "xz"), [True, False, True, False])
    # (x, θ): the wrist x = r_x - cos r_θ must lie within l1 + l2 = 2.
    assert_array_equal(arm.is_reachable(targets, "xtheta"), [True, True, True, True])
    assert_array_equal(arm.is_reachable([[3.5, 0.0, 0.0]], "xtheta"), [False])
    assert_array_equal(arm.is_reachable([[0.0, 3.5, 0.0]], "ztheta"), [False])


# --- the decomposition u = A⁺b + Nπ ---------------------------------------------------


def test_task_component_satisfies_constraint(toy_datasets, arm_datasets):
    for data in _all_datasets(toy_datasets, arm_datasets):
        assert_allclose(np.einsum("nsa,na->ns", data.A, data.U_ts), data.b, rtol=0, atol=1e-12)
        assert_allclose(np.einsum("nsa,na->ns", data.A, data.U), data.b, rtol=0, atol=1e-12)


def test_null_space_component_properties(toy_datasets, arm_datasets):
    for data in _all_datasets(toy_datasets, arm_datasets):
        assert_allclose(np.einsum("nab,nb->na", data.N, data.U_ns), data.U_ns, atol=1e-12)
        assert_allclose(np.einsum("nab,nb->na", data.N, data.Pi), data.U_ns, atol=1e-12)
        assert_allclose(np.einsum("na,na->n", data.U_ts, data.U_ns), 0.0, atol=1e-12)
        assert_allclose(data.U, data.U_ts + data.U_ns, rtol=0, atol=1e-14)


def test_projection_symmetric_idempotent_with_correct_rank(toy_datasets, arm_datasets):
    for data in _all_datasets(toy_datasets, arm_datasets):
        n_action = data.U.shape[1]
        assert_allclose(data.N, np.swapaxes(data.N, 1, 2), rtol=0, atol=1e-14)
        assert_allclose(data.N @ data.N, data.N, rtol=0, atol=1e-12)
        assert_allclose(data.A @ data.N, 0.0, atol=1e-12)
        ranks = np.linalg.matrix_rank(data.N, tol=1e-8)
        assert_array_equal(ranks, n_action - data.n_constraints)


# --- toy system -----------------------------------------------------------------------


def test_toy_constraint_and_task_policy(toy_datasets):
    for data in toy_datasets.values():
        theta = data.info["theta"]
        assert 0 < theta <= np.pi
        alpha = data.A[:, 0, :]
        assert_allclose(np.linalg.norm(alpha, axis=1), 1.0, rtol=0, atol=1e-15)
        assert_allclose(alpha, np.broadcast_to([np.cos(theta), np.sin(theta)], alpha.shape))
        targets = data.info["per_sample"]["targets"]
        assert np.all((targets >= -2) & (targets <= 2))
        assert_allclose(data.b[:, 0], 0.1 * (targets - data.X @ alpha[0]), rtol=0, atol=1e-15)
        assert np.all(np.abs(data.X) < 1)
        assert_array_equal(data.trajectory, np.arange(data.n_samples))


@settings(max_examples=50, deadline=None)
@given(theta=st.floats(1e-6, np.pi))
def test_toy_projection_is_complement_of_alpha_for_any_theta(theta):
    data = make_toy(5, "linear", theta=theta, random_state=0)
    alpha = np.array([np.cos(theta), np.sin(theta)])
    expected = np.eye(2) - np.outer(alpha, alpha)
    assert_allclose(data.N, np.broadcast_to(expected, (5, 2, 2)), rtol=0, atol=1e-14)


def test_linear_policy_hand_computed():
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, -0.5]])
    # -L (x, 1): (0, 1); (-2, -1 + 1); (-(1 - 2), -(0.5 - 1.5 - 1)).
    assert_allclose(linear_policy(X), [[0.0, 1.0], [-2.0, 0.0], [1.0, 2.0]], atol=ATOL)


def test_sinusoidal_policy_hand_computed():
    X = np.array([[0.0, 0.0], [0.0, -0.5], [0.5, 0.0], [1.0, -0.5]])
    expected = [[0.0, 0.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]]
    assert_allclose(sinusoidal_policy(X), expected, rtol=0, atol=ATOL)


def test_limit_cycle_policy_hand_computed():
    # ṙ = r(0.75 - r²) vanishes at r = √0.75; there π is pure rotation at 1 rad/s.
    radius = np.sqrt(0.75)
    angles = np.linspace(0, 2 * np.pi, 7)
    X = radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    Pi = limit_cycle_policy(X)
    assert_allclose(np.einsum("na,na->n", Pi, X) / radius, 0.0, atol=ATOL)
    assert_allclose(Pi, np.stack([-X[:, 1], X[:, 0]], axis=1), rtol=0, atol=ATOL)
    # At x = (0.5, 0): ṙ = 0.5 (0.75 - 0.25) = 0.25 outwards, r φ̇ = 0.5 upwards.
    assert_allclose(limit_cycle_policy([[0.5, 0.0]]), [[0.25, 0.5]], rtol=0, atol=ATOL)


def test_toy_uses_requested_policy(toy_datasets):
    functions = {
        "linear": linear_policy,
        "limit_cycle": limit_cycle_policy,
        "sinusoidal": sinusoidal_policy,
    }
    for policy, data in toy_datasets.items():
        assert_allclose(data.info["per_sample"]["Pi_clean"], functions[policy](data.X))


def test_toy_noise_has_requested_fraction_of_variance():
    fraction = 0.2
    data = make_toy(20000, "limit_cycle", noise=fraction, random_state=3)
    Pi_clean = data.info["per_sample"]["Pi_clean"]
    U_clean = data.U_ts + np.einsum("nab,nb->na", data.N, Pi_clean)
    clean_variance = U_clean.var(axis=0).sum()
    noise_variance = (data.Pi - Pi_clean).var(axis=0).sum()
    # The sample variance of 40000 Gaussian numbers is within 0.7 % (1 s.d.).
    assert_allclose(noise_variance / clean_variance, fraction, rtol=0.05)
    # Only the null-space half of the isotropic noise reaches u.
    added_variance = data.U.var(axis=0).sum() - clean_variance
    assert_allclose(added_variance / clean_variance, fraction / 2, rtol=0.15)


def test_toy_without_noise_has_clean_policy():
    data = make_toy(50, "sinusoidal", random_state=0)
    assert_array_equal(data.Pi, data.info["per_sample"]["Pi_clean"])
    assert data.info["noise_std"] == 0.0


# --- arm -------------------------------------------------------------------------------


def test_arm_reaches_targets_in_constrained_coordinates(arm_datasets):
    arm = ThreeLinkArm()
    for data in arm_datasets.values():
        rows = data.info["selection_rows"]
        targets = data.info["targets"] @ rows.T
        start_error = np.linalg.norm(
            arm.forward_kinematics(data.info["start_states"]) @ rows.T - targets, axis=1
        )
        final_error = np.linalg.norm(
            arm.forward_kinematics(data.info["final_states"]) @ rows.T - targets, axis=1
        )
        # Ideal first-order decay with K dt = 0.05 over 50 steps gives 0.95**50 ≈ 0.077.
        assert np.all(final_error < 0.1 * start_error)
        assert np.median(final_error / start_error) == pytest.approx(0.95**50, rel=0.2)


def test_arm_dataset_layout(arm_datasets):
    for constraint, data in arm_datasets.items():
        n_trajectories, n_steps = 20, 50
        assert data.n_samples == n_trajectories * n_steps
        assert data.n_constraints == 2
        assert data.A.shape == (1000, 2, 3)
        assert_array_equal(data.trajectory, np.repeat(np.arange(n_trajectories), n_steps))
        assert_array_equal(data.info["selection_matrix"], SELECTION_MATRICES[constraint])
        assert data.info["targets"].shape == (n_trajectories, 3)
        assert_allclose(data.Pi, -data.X, rtol=0, atol=0)
        start = data.info["start_states"]
        assert np.all(np.rad2deg(start) >= [0, 90, 0]) and np.all(
            np.rad2deg(start) <= [10, 100, 10]
        )
        assert_allclose(data.X[data.info["per_sample"]["time_index"] == 0], start, atol=0)
        # Euler steps: q_{t+1} = q_t + dt u_t inside each trajectory.
        X = data.X.reshape(n_trajectories, n_steps, 3)
        U = data.U.reshape(n_trajectories, n_steps, 3)
        assert_allclose(X[:, 1:], X[:, :-1] + data.info["dt"] * U[:, :-1], rtol=0, atol=1e-14)


def test_arm_ground_truth_matches_definitions(arm_datasets):
    arm = ThreeLinkArm()
    for data in arm_datasets.values():
        rows = data.info["selection_rows"]
        assert_allclose(data.A, np.einsum("sj,njk->nsk", rows, arm.jacobian(data.X)), atol=ATOL)
        targets = data.info["targets"][data.trajectory]
        expected_b = data.info["gain"] * (targets - arm.forward_kinematics(data.X)) @ rows.T
        assert_allclose(data.b, expected_b, rtol=0, atol=ATOL)


def test_rollout_with_true_projection_reproduces_make_arm(arm_datasets):
    arm = ThreeLinkArm()
    for constraint, data in arm_datasets.items():
        targets = data.info["targets"]
        states, actions = rollout(
            data.info["start_states"],
            50,
            projection=_true_projection(arm, constraint),
            task_velocity=lambda q, targets=targets: targets - arm.forward_kinematics(q),
            policy=lambda q: -q,
            dt=data.info["dt"],
            arm=arm,
        )
        assert states.shape == (20, 51, 3) and actions.shape == (20, 50, 3)
        assert_allclose(states[:, :-1].reshape(-1, 3), data.X, rtol=0, atol=1e-10)
        assert_allclose(states[:, -1], data.info["final_states"], rtol=0, atol=1e-10)
        assert_allclose(actions.reshape(-1, 3), data.U, rtol=0, atol=1e-10)


def test_rollout_does_not_modify_input_and_checks_callables():
    q0 = np.deg2rad([[5.0, 95.0, 5.0], [2.0, 92.0, 8.0]])
    original = q0.copy()

    def mutating_policy(q):
        q *= 2.0  # a careless callable must not corrupt the simulation
        return -q

    kwargs = {"task_velocity": lambda q: np.zeros((2, 3)), "policy": mutating_policy}
    states, _ = rollout(
        q0, 3, projection=lambda q: np.broadcast_to(np.eye(3), (2, 3, 3)), **kwargs
    )
    assert_array_equal(q0, original)
    assert_allclose(states[:, 0], original, atol=0)
    with pytest.raises(ValueError, match="projection"):
        rollout(q0, 3, projection=lambda q: np.eye(3), **kwargs)


def test_rollout_single_start_state_is_one_trajectory():
    states, actions = rollout(
        np.zeros(3),
        4,
        projection=lambda q: np.zeros((1, 3, 3)),
        task_velocity=lambda q: np.ones((1, 3)),
        policy=lambda q: np.zeros((1, 3)),
    )
    assert states.shape == (1, 5, 3) and actions.shape == (1, 4, 3)


# --- reproducibility, validation and the dataset container ---------------------------


@pytest.mark.parametrize(
    "make",
    [
        lambda s: make_toy(30, "linear", random_state=s),
        lambda s: make_arm("xz", 3, 5, random_state=s),
    ],
)
def test_same_seed_same_data_different_seed_different_data(make):
    first, second, other = make(7), make(7), make(8)
    for name in ("X", "U", "A", "b", "N"):
        assert_array_equal(getattr(first, name), getattr(second, name))
    assert not np.allclose(first.X, other.X)


def test_generator_is_accepted_and_advanced():
    rng = np.random.default_rng(0)
    first, second = make_toy(10, random_state=rng), make_toy(10, random_state=rng)
    assert not np.allclose(first.X, second.X)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: make_toy(10, "circle"), "policy"),
        (lambda: make_toy(0), "n_samples"),
        (lambda: make_toy(10, noise=-0.1), "noise"),
        (lambda: make_toy(10, random_state="seed"), "random_state"),
        (lambda: make_arm("xy"), "constraint"),
        (lambda: make_arm("xz", n_trajectories=0), "n_trajectories"),
        (lambda: make_arm("xz", n_steps=2.5), "n_steps"),
        (lambda: make_arm("xz", dt=0.0), "dt"),
        (lambda: make_arm("xz", gain=-1.0), "gain"),
        (lambda: ThreeLinkArm((1.0, -1.0, 1.0)), "lengths"),
        (lambda: ThreeLinkArm().jacobian(np.zeros((4, 2))), "shape"),
        (lambda: ThreeLinkArm().forward_kinematics([np.nan, 0, 0]), "finite"),
        (lambda: selection_rows(np.eye(2)), "shape"),
    ],
)
def test_bad_inputs_raise_value_error(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_unreachable_targets_are_redrawn_or_refused():
    short_arm = ThreeLinkArm((0.001, 0.001, 0.001))
    with pytest.raises(ValueError, match="reaches too few targets"):
        make_arm("xz", 2, 2, arm=short_arm, random_state=0)
    arm = ThreeLinkArm((0.6, 0.6, 0.6))
    data = make_arm("xz", 30, 2, arm=arm, random_state=0)
    assert np.all(arm.is_reachable(data.info["targets"], "xz"))


def test_subset_copies_and_slices_per_sample_info(arm_datasets):
    data = arm_datasets["xz"]
    train = data.subset(np.isin(data.trajectory, [0, 3]))
    assert train.n_samples == 100
    assert_array_equal(np.unique(train.trajectory), [0, 3])
    assert train.info["per_sample"]["time_index"].shape == (100,)
    assert not np.shares_memory(train.X, data.X)
    indexed = data.subset(np.arange(5))
    assert_array_equal(indexed.U, data.U[:5])
    assert data.subset([]).n_samples == 0
    with pytest.raises(ValueError, match="mask"):
        data.subset(np.ones(3, dtype=bool))


def test_dataset_rejects_inconsistent_shapes(toy_datasets):
    data = toy_datasets["linear"]
    fields = {name: getattr(data, name) for name in ("X", "U", "U_ts", "U_ns", "Pi", "A", "b")}
    with pytest.raises(ValueError, match="N must have shape"):
        ConstrainedDataset(**fields, N=data.N[:-1], trajectory=data.trajectory)
