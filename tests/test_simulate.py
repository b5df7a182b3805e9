"""simulate: Euler rollouts of u = (I − N) v + N π against closed forms and recorded data."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cclearn import ProjectionLearner
from cclearn._policy import PolicyLearner
from cclearn._simulate import constraint_projection, simulate
from cclearn.systems import TASK_GAIN, limit_cycle_policy, make_toy


def test_first_action_reproduces_recorded_toy_data():
    data = make_toy(30, "limit_cycle", theta=0.7, random_state=0)
    alpha = data.info["alpha"]
    targets = data.info["per_sample"]["targets"]
    _, actions = simulate(
        data.X,
        1,
        policy=limit_cycle_policy,
        projection=constraint_projection(alpha[None]),
        task=lambda X: TASK_GAIN * (targets - X @ alpha)[:, None] * alpha,
        dt=0.1,
    )
    np.testing.assert_allclose(actions[:, 0], data.U, atol=1e-14)


@given(
    gain=st.floats(0.1, 2.0),
    start=st.lists(st.floats(-1, 1), min_size=2, max_size=2),
    theta=st.floats(0, np.pi),
)
@settings(max_examples=30, deadline=None)
def test_linear_system_matches_the_discrete_closed_form(gain, start, theta):
    # π = −g x under a constant constraint with v = 0: x_{t+1} = (I − dt g N) x_t
    alpha = np.array([[np.cos(theta), np.sin(theta)]])
    projection = constraint_projection(alpha)
    dt, n = 0.05, 20
    states, actions = simulate(
        np.array(start), n, policy=lambda X: -gain * X, projection=projection, dt=dt
    )
    N = projection(np.zeros((1, 2)))[0]
    step = np.eye(2) - dt * gain * N
    expected = np.array([np.linalg.matrix_power(step, t) @ start for t in range(n + 1)])
    np.testing.assert_allclose(states[0], expected, atol=1e-12)
    np.testing.assert_allclose(states[:, 1:], states[:, :-1] + dt * actions, atol=1e-14)
    # motion stays in the null space: the constrained coordinate never changes
    np.testing.assert_allclose(states[0] @ alpha[0], start @ alpha[0], atol=1e-12)


def test_unconstrained_and_task_only():
    x0 = np.array([[0.5, 0.0], [0.0, -0.3]])
    states, _ = simulate(x0, 5, policy=lambda X: np.ones_like(X), dt=0.1)
    np.testing.assert_allclose(states[:, -1], x0 + 0.5)
    # N = 0 (fully constrained): only the task acts
    states, _ = simulate(
        x0,
        3,
        policy=lambda X: 100 * np.ones_like(X),
        projection=lambda X: np.zeros((X.shape[0], 2, 2)),
        task=lambda X: -X,
        dt=0.5,
    )
    np.testing.assert_allclose(states[:, -1], x0 * 0.5**3)


def test_learnt_models_plug_in_and_inputs_unchanged():
    data = make_toy(120, "limit_cycle", theta=0.3, random_state=0)
    learner = ProjectionLearner(kind="state_independent", random_state=0).fit(data.X, data.U)
    policy = PolicyLearner(random_state=0).fit(data.X, learner.predict_null_space(data.X))
    x0 = data.X[:4].copy()
    before = x0.copy()
    states, actions = simulate(
        x0, 10, policy=policy.predict, projection=learner.predict_projection, dt=0.05
    )
    assert states.shape == (4, 11, 2) and actions.shape == (4, 10, 2)
    assert np.isfinite(states).all()
    np.testing.assert_array_equal(x0, before)


def test_callables_get_copies():
    def greedy(X):
        X[:] = 99.0  # must not leak into the simulation
        return np.zeros_like(X)

    states, _ = simulate(np.zeros((1, 2)), 2, policy=greedy, dt=0.1)
    np.testing.assert_array_equal(states, 0.0)


def test_errors():
    x0 = np.zeros((2, 2))
    zero = lambda X: np.zeros_like(X)  # noqa: E731
    with pytest.raises(ValueError, match=r"policy\(x\) must return shape \(2, 2\)"):
        simulate(x0, 2, policy=lambda X: np.zeros(2), dt=0.1)
    with pytest.raises(ValueError, match=r"projection\(x\) must return shape"):
        simulate(x0, 2, policy=zero, projection=lambda X: np.zeros((2, 2)), dt=0.1)
    with pytest.raises(ValueError, match="NaN or infinity"):
        simulate(x0, 2, policy=lambda X: np.full_like(X, np.nan), dt=0.1)
    with pytest.raises(ValueError, match="needs a projection"):
        simulate(x0, 2, policy=zero, task=zero, dt=0.1)
    with pytest.raises(ValueError, match="callable"):
        simulate(x0, 2, policy=np.eye(2), dt=0.1)
    with pytest.raises(ValueError, match="required"):
        simulate(x0, 2, policy=None, dt=0.1)
    with pytest.raises(ValueError, match="positive"):
        simulate(x0, 2, policy=zero, dt=0.0)
    with pytest.raises(ValueError, match="positive integer"):
        simulate(x0, 0, policy=zero, dt=0.1)
    with pytest.raises(ValueError, match="NaN"):
        simulate(np.array([[np.nan, 0.0]]), 2, policy=zero, dt=0.1)
    with pytest.raises(ValueError, match="diverged"):
        simulate(np.ones((1, 2)), 5, policy=lambda X: np.full_like(X, 1e308), dt=10.0)
