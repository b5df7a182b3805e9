"""cclearn.kinematics without an oracle: the Jacobian against finite differences of the
forward kinematics, DH rows against the DH product written out, the rows argument, input
validation, joint limits, and the Jacobian callable in a selection-kind fit."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import ConstraintModel
from cclearn.kinematics import JacobianFunction, SerialChain, iiwa14, panda
from cclearn.kinematics._frames import rotation_x, rotation_z, rpy_transform, transform
from cclearn.metrics import subspace_distance
from cclearn.systems._projection import constrained_action


def _random_rotation(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def _random_chain(seed, n_joints=5):
    """A chain with random origins, random (unnormalised) axes and a random flange."""
    rng = np.random.default_rng(seed)
    origins = [transform(_random_rotation(rng), rng.normal(0, 0.3, 3)) for _ in range(n_joints)]
    axes = rng.normal(size=(n_joints, 3)) * rng.uniform(0.5, 2, (n_joints, 1))
    flange = transform(_random_rotation(rng), rng.normal(0, 0.2, 3))
    return SerialChain(np.stack(origins), axes, flange=flange)


def _hand():
    # an arbitrary tool transform, to check tool composition
    return rpy_transform([0.01, -0.02, 0.1034], [0.3, -0.2, -np.pi / 4])


CHAINS = {
    "panda": panda,
    "panda with tool": lambda: panda(tool=_hand()),
    "iiwa14": iiwa14,
    "random": lambda: _random_chain(3),
}


def _configurations(chain, n, seed):
    rng = np.random.default_rng(seed)
    if np.isfinite(chain.lower).all():
        return chain.random_configurations(n, random_state=rng)
    return rng.uniform(-np.pi, np.pi, (n, chain.n_joints))


@pytest.mark.parametrize("name", list(CHAINS))
def test_jacobian_is_the_derivative_of_forward_kinematics(name):
    chain = CHAINS[name]()
    q = _configurations(chain, 50, seed=1)
    J = chain.jacobian(q)
    poses = chain.forward_kinematics(q)
    step = 1e-6
    for j in range(chain.n_joints):
        shift = np.zeros(chain.n_joints)
        shift[j] = step
        ahead, behind = chain.forward_kinematics(q + shift), chain.forward_kinematics(q - shift)
        d_position = (ahead[:, :3, 3] - behind[:, :3, 3]) / (2 * step)
        # the angular velocity is the skew part of dR/dq Rᵀ
        d_rotation = (ahead[:, :3, :3] - behind[:, :3, :3]) / (2 * step)
        W = d_rotation @ np.swapaxes(poses[:, :3, :3], 1, 2)
        omega = 0.5 * np.stack(
            [W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]], axis=1
        )
        assert_allclose(J[:, :3, j], d_position, rtol=0, atol=1e-8)
        assert_allclose(J[:, 3:, j], omega, rtol=0, atol=1e-8)
        # and dR/dq Rᵀ is skew-symmetric, as it must be for a rotation
        assert_allclose(W, -np.swapaxes(W, 1, 2), rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", list(CHAINS))
def test_poses_are_rigid_transforms(name):
    chain = CHAINS[name]()
    poses = chain.forward_kinematics(_configurations(chain, 40, seed=2))
    R = poses[:, :3, :3]
    assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-13)
    assert_allclose(np.linalg.det(R), 1.0, atol=1e-13)
    assert_allclose(poses[:, 3], np.broadcast_to([0, 0, 0, 1.0], (40, 4)), atol=0)


def _dh_product(table, q, convention):
    """The DH product of one configuration, written out factor by factor."""
    pose = np.eye(4)
    for (a, alpha, d, offset), angle in zip(table, q, strict=True):
        theta = angle + offset
        if convention == "standard":
            factors = [
                transform(rotation_z(theta)),
                transform(translation=[0, 0, d]),
                transform(translation=[a, 0, 0]),
                transform(rotation_x(alpha)),
            ]
        else:
            factors = [
                transform(rotation_x(alpha)),
                transform(translation=[a, 0, 0]),
                transform(rotation_z(theta)),
                transform(translation=[0, 0, d]),
            ]
        for factor in factors:
            pose = pose @ factor
    return pose


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_dh_rows_give_the_dh_product(convention):
    rng = np.random.default_rng(4)
    table = np.column_stack(
        [
            rng.normal(0, 0.3, 6),
            rng.uniform(-np.pi, np.pi, 6),
            rng.normal(0, 0.3, 6),
            rng.uniform(-1, 1, 6),
        ]
    )
    tool = _hand()
    chain = SerialChain.from_dh(table, convention=convention, tool=tool)
    q = rng.uniform(-np.pi, np.pi, (20, 6))
    expected = np.stack([_dh_product(table, row, convention) @ tool for row in q])
    assert_allclose(chain.forward_kinematics(q), expected, rtol=0, atol=1e-13)


def test_panda_at_zero_is_the_documented_stretched_pose():
    # q = 0: the flange points down, 0.088 m out and 0.333 + 0.316 + 0.384 - 0.107 m up
    pose = panda().forward_kinematics(np.zeros(7))
    assert_allclose(pose[:3, 3], [0.088, 0.0, 0.926], atol=1e-15)
    assert_allclose(pose[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-15)


def test_iiwa_at_zero_stands_upright():
    pose = iiwa14().forward_kinematics(np.zeros(7))
    assert_allclose(pose[:3, 3], [0.0, 0.0, 0.36 + 0.42 + 0.4 + 0.126], atol=1e-15)
    assert_allclose(pose[:3, :3], np.eye(3), atol=1e-15)


def test_rows_select_operational_space_rows():
    chain = panda()
    q = chain.random_configurations(30, random_state=5)
    J = chain.jacobian(q)
    assert chain.jacobian(q, rows=[0, 1, 2]).shape == (30, 3, 7)
    assert_allclose(chain.jacobian(q, rows=[0, 1, 2]), J[:, :3], rtol=0, atol=0)
    assert_allclose(chain.jacobian(q, rows=[5, 0]), J[:, [5, 0]], rtol=0, atol=0)
    mask = np.array([True, False, True, False, False, True])
    assert_allclose(chain.jacobian(q, rows=mask), J[:, [0, 2, 5]], rtol=0, atol=0)


@pytest.mark.parametrize("rows", [[6], [-1], [0, 0], [], [0.5], "xyz", [[0, 1]], [True, False]])
def test_bad_rows_are_rejected(rows):
    with pytest.raises(ValueError, match="rows"):
        panda().jacobian(np.zeros(7), rows=rows)
    with pytest.raises(ValueError, match="rows"):
        panda().jacobian_function(rows)


def test_one_configuration_and_the_callers_array():
    chain = iiwa14()
    q = chain.random_configurations(4, random_state=6)
    kept = q.copy()
    J, poses = chain.jacobian(q), chain.forward_kinematics(q)
    assert_allclose(chain.jacobian(q[1]), J[1], rtol=0, atol=0)
    assert_allclose(chain.forward_kinematics(list(q[2])), poses[2], rtol=0, atol=0)
    assert chain.jacobian(q[1], rows=[3, 4]).shape == (2, 7)
    assert_allclose(q, kept, rtol=0, atol=0)


def test_many_configurations_cross_blocks():
    # more configurations than one block of the implementation, each the same as alone
    chain = panda()
    q = chain.random_configurations(5000, random_state=7)
    J = chain.jacobian(q)
    picks = [0, 2047, 2048, 4095, 4999]
    assert_allclose(J[picks], chain.jacobian(q[picks]), rtol=0, atol=1e-15)
    assert_allclose(
        chain.forward_kinematics(q)[picks], chain.forward_kinematics(q[picks]), atol=1e-15
    )


@pytest.mark.parametrize(
    ("q", "message"),
    [
        (np.zeros(6), r"shape \(n_samples, 7\)"),
        (np.zeros((3, 8)), r"shape \(n_samples, 7\)"),
        (np.full(7, np.nan), "finite"),
        ("seven", "numeric"),
    ],
)
def test_bad_configurations_are_rejected(q, message):
    with pytest.raises(ValueError, match=message):
        panda().jacobian(q)
    with pytest.raises(ValueError, match=message):
        panda().forward_kinematics(q)


def test_bad_chains_are_rejected():
    origins, axes = np.stack([np.eye(4)] * 2), np.eye(3)[:2]
    with pytest.raises(ValueError, match="rigid"):
        SerialChain(np.stack([np.eye(4), 2 * np.eye(4)]), axes)
    with pytest.raises(ValueError, match=r"origins must have shape \(n_joints, 4, 4\)"):
        SerialChain(np.eye(4), axes)
    with pytest.raises(ValueError, match="one row per joint"):
        SerialChain(origins, np.eye(3))
    with pytest.raises(ValueError, match="non-zero"):
        SerialChain(origins, [[0, 0, 1], [0, 0, 0]])
    with pytest.raises(ValueError, match="lower must be <= upper"):
        SerialChain(origins, axes, lower=[0, 1], upper=[1, 0])
    with pytest.raises(ValueError, match="upper must be 2 numbers"):
        SerialChain(origins, axes, upper=[1, 2, 3])
    with pytest.raises(ValueError, match="joint_names must name 2"):
        SerialChain(origins, axes, joint_names=["a"])
    with pytest.raises(ValueError, match="rigid"):
        SerialChain(origins, axes, flange=np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="convention"):
        SerialChain.from_dh(np.zeros((2, 4)), convention="craig")
    with pytest.raises(ValueError, match="4 column"):
        SerialChain.from_dh(np.zeros((2, 3)))


def test_chain_arrays_are_read_only_copies():
    origins = np.stack([np.eye(4)] * 2)
    chain = SerialChain(origins, [[0, 0, 2.0], [1, 0, 0]])
    origins[0, 0, 3] = 5.0
    assert chain.origins[0, 0, 3] == 0.0
    assert_allclose(chain.axes[0], [0, 0, 1.0])
    with pytest.raises(ValueError, match="read-only"):
        chain.axes[0, 0] = 1.0


def test_joint_limits():
    chain = panda()
    q = chain.random_configurations(1000, random_state=8)
    assert q.shape == (1000, 7)
    assert chain.within_limits(q).all()
    # the draws fill the range (not, say, one corner of it)
    assert_allclose(q.min(axis=0), chain.lower, atol=0.1 * (chain.upper - chain.lower).max())
    outside = q[:3].copy()
    outside[0, 3] = 0.0  # joint 4 of the Panda must stay below -0.0698
    outside[1, 5] = chain.upper[5] + 1e-9
    assert chain.within_limits(outside).tolist() == [False, False, True]
    free = SerialChain(np.stack([np.eye(4)]), [[0, 0, 1]])
    assert free.within_limits([[1e6]]).tolist() == [True]
    with pytest.raises(ValueError, match="finite joint limits"):
        free.random_configurations(3)
    with pytest.raises(ValueError, match="n_samples"):
        chain.random_configurations(0)


def test_jacobian_function_is_the_jacobian_and_pickles():
    chain = panda()
    q = chain.random_configurations(20, random_state=9)
    function = chain.jacobian_function(rows=[0, 1, 2])
    assert isinstance(function, JacobianFunction)
    assert "v_x" in repr(function)
    assert_allclose(function(q), chain.jacobian(q, rows=[0, 1, 2]), rtol=0, atol=0)
    restored = pickle.loads(pickle.dumps(function))
    assert_allclose(restored(q), function(q), rtol=0, atol=0)
    assert chain.jacobian_function()(q).shape == (20, 6, 7)
    with pytest.raises(ValueError, match="7 column"):
        function(np.zeros((3, 8)))
    with pytest.raises(ValueError, match="2-D"):
        function(np.zeros(7))
    with pytest.raises(ValueError, match="SerialChain"):
        JacobianFunction("panda")


def _selection_data(chain, jacobian, selection, n_samples, seed):
    """u = A⁺ b + N π with A = Λ J(q): Λ holds some operational rows of ``jacobian``.

    b is small (task velocities of 5 cm/s or 0.05 rad/s) because A⁺ is large near the
    singular configurations that a uniform draw meets: with b ~ N(0, 1) the task part would
    carry 40 times the energy of the null-space part and the rank rule's tolerance (a share
    of the total energy) would admit orientation rows too."""
    rng = np.random.default_rng(seed)
    X = chain.random_configurations(n_samples, random_state=rng)
    A = np.einsum("st,ntq->nsq", selection, jacobian(X))
    b = rng.normal(0.0, 0.05, size=(n_samples, selection.shape[0]))
    Pi = rng.normal(size=(n_samples, chain.n_joints))
    U, U_ts, U_ns, N = constrained_action(A, b, Pi)
    return X, A, U_ts, U_ns


@pytest.mark.parametrize(
    ("rows", "held"),
    [
        (None, [0, 1, 2]),  # all six rows; the hand's position is held, its orientation free
        ([0, 1, 2], [0, 2]),  # position rows only; x and z held
    ],
)
def test_jacobian_function_in_a_selection_fit_finds_the_held_rows(rows, held):
    chain = panda()
    jacobian = chain.jacobian_function(rows)
    n_task = 6 if rows is None else len(rows)
    selection = np.eye(n_task)[held]
    X, A, U_ts, U_ns = _selection_data(chain, jacobian, selection, 300, seed=10)
    model = ConstraintModel("selection", jacobian=jacobian, random_state=0).fit(X, U_ns, U_ts)
    assert model.n_constraints_ == len(held)
    assert model.selection_.shape == (len(held), n_task)
    # Λ is found up to a rotation of its rows: compare row spaces in task space
    assert subspace_distance(selection[None], model.selection_[None])[0] < 1e-6
    assert np.max(subspace_distance(A, model.predict_constraint(X))) < 1e-6
