"""Roll out constrained behaviour u = (I − N) v + N π for velocity-controlled systems.

For a system whose action is the state velocity (ẋ = u, e.g. the toy system of §4.2),
trajectories under any — true, learnt or new — combination of projection, task and
null-space policy are simulated by Euler steps x ← x + dt·u with

    u(x) = (I − N(x)) v(x) + N(x) π(x).

Notation (paper → code)
-----------------------
x                   ``states``       state; the action u = ẋ has the same dimension d
N(x)                ``projection``   null-space projection I − A⁺A, true or learnt Ñ
v(x)                ``task``         desired velocity of the task, in state coordinates
π(x)                ``policy``       null-space policy, true or learnt π̃
u                   ``actions``      applied action

Why (I − N) v: for the true N = I − A⁺A and a desired velocity with A v = b, the task term
is (I − N) v = A⁺A v = A⁺b, the paper's u_ts. Specifying the task as v rather than as b
lets a learnt Ñ be used without its Ã, which is only determined up to an invertible mix
of its rows. For the toy system with constraint normal α̂ and attractor b = β (ρ* − α̂·x),
v(x) = α̂ b(x).

A fitted :class:`~cclearn.ProjectionLearner`'s ``predict_projection`` and a fitted
:class:`~cclearn._policy.PolicyLearner`'s ``predict`` plug straight in. For the three-link
arm, whose action is the joint velocity and whose task is given in end-effector space, use
:func:`cclearn.systems.rollout`, which maps ṙ_des through the Jacobian.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._linalg import null_space_projection
from ._validation import check_matrix, check_nonnegative_float, check_positive_int

__all__ = ["constraint_projection", "simulate"]

StateFunction = Callable[[NDArray[np.float64]], ArrayLike]


def _checked(value: ArrayLike, shape: tuple[int, ...], name: str, step: int) -> NDArray:
    try:
        value = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}(x) must return a numeric array; got {exc}") from None
    if value.shape != shape:
        raise ValueError(
            f"{name}(x) must return shape {shape} for states of shape {(shape[0], shape[1])}; "
            f"got {value.shape} at step {step}."
        )
    if not np.isfinite(value).all():
        raise ValueError(f"{name}(x) returned NaN or infinity at step {step}.")
    return value


def constraint_projection(constraint: ArrayLike | StateFunction) -> StateFunction:
    """The projection N(x) = I − A⁺(x) A(x) of a constant or state-dependent constraint.

    Parameters
    ----------
    constraint : array-like of shape (S, d), or callable
        A constant constraint matrix A, or a function of states (n, d) returning A(x) of
        shape (n, S, d).

    Returns
    -------
    callable
        States (n, d) → projections of shape (n, d, d).

    Examples
    --------
    >>> import numpy as np
    >>> N = constraint_projection([[1.0, 0.0]])
    >>> N(np.zeros((1, 2)))[0].tolist()
    [[0.0, 0.0], [0.0, 1.0]]
    """
    if callable(constraint):

        def projection(X: NDArray[np.float64]) -> NDArray[np.float64]:
            A = np.asarray(constraint(X), dtype=np.float64)
            if A.ndim != 3 or A.shape[0] != X.shape[0] or A.shape[2] != X.shape[1]:
                raise ValueError(
                    f"constraint(x) must return shape ({X.shape[0]}, S, {X.shape[1]}); "
                    f"got {A.shape}."
                )
            return null_space_projection(A)

        return projection

    A = check_matrix(constraint, "constraint")
    N = null_space_projection(A)

    def constant(X: NDArray[np.float64]) -> NDArray[np.float64]:
        if X.shape[1] != N.shape[0]:
            raise ValueError(
                f"the constraint has {N.shape[0]} columns but the states have {X.shape[1]}."
            )
        return np.broadcast_to(N, (X.shape[0], *N.shape)).copy()

    return constant


def simulate(
    x0: ArrayLike,
    n_steps: int,
    *,
    policy: StateFunction,
    projection: StateFunction | None = None,
    task: StateFunction | None = None,
    dt: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Euler-integrate ẋ = (I − N(x)) v(x) + N(x) π(x) from several start states at once.

    Parameters
    ----------
    x0 : array-like of shape (n_trajectories, d) or (d,)
        Start states; a single state is one trajectory.
    n_steps : int
        Number of Euler steps.
    policy : callable
        π: states (n_trajectories, d) → (n_trajectories, d), e.g.
        ``PolicyLearner.predict`` or :func:`cclearn.systems.limit_cycle_policy`.
    projection : callable, optional
        N: states (n_trajectories, d) → (n_trajectories, d, d), e.g.
        ``ProjectionLearner.predict_projection`` or :func:`constraint_projection`.
        ``None`` means no constraint (N = I, u = π).
    task : callable, optional
        v: states (n_trajectories, d) → (n_trajectories, d), the task's desired velocity;
        only (I − N) v acts. ``None`` means v = 0 (the null-space policy alone).
    dt : float
        Time step, > 0.

    Returns
    -------
    states : ndarray of shape (n_trajectories, n_steps + 1, d)
        Including the start states.
    actions : ndarray of shape (n_trajectories, n_steps, d)
        The action u applied at each step, so ``states[:, t + 1] = states[:, t] +
        dt * actions[:, t]``.

    Raises
    ------
    ValueError
        On invalid arguments, a task without a projection (it could not act), or when a
        callable returns a wrong shape or non-finite values, or the state diverges.

    Notes
    -----
    Each callable receives a copy of the current states, so it cannot alter the
    simulation; the caller's ``x0`` is not modified.
    """
    if not hasattr(x0, "toarray") and np.ndim(x0) == 1:
        x0 = np.reshape(x0, (1, -1))
    x0 = check_matrix(x0, "x0")
    n_steps = check_positive_int(n_steps, "n_steps")
    dt = check_nonnegative_float(dt, "dt")
    if dt == 0:
        raise ValueError("dt must be positive; got 0.")
    for name, function in (("policy", policy), ("projection", projection), ("task", task)):
        if function is not None and not callable(function):
            raise ValueError(
                f"{name} must be a callable of the states (or None); got "
                f"{type(function).__name__}."
            )
    if policy is None:
        raise ValueError("policy is required: pass a callable π(x), states (n, d) → (n, d).")
    if task is not None and projection is None:
        raise ValueError(
            "a task needs a projection: without a constraint (N = I) the task term "
            "(I − N) v vanishes. Pass projection=..., or task=None."
        )

    n, d = x0.shape
    states = np.empty((n, n_steps + 1, d))
    actions = np.empty((n, n_steps, d))
    states[:, 0] = x0
    for t in range(n_steps):
        x = states[:, t]
        Pi = _checked(policy(x.copy()), (n, d), "policy", t)
        if projection is None:
            u = Pi
        else:
            N = _checked(projection(x.copy()), (n, d, d), "projection", t)
            v = np.zeros((n, d)) if task is None else _checked(task(x.copy()), (n, d), "task", t)
            u = v + np.einsum("nij,nj->ni", N, Pi - v)
        actions[:, t] = u
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is checked next
            states[:, t + 1] = x + dt * u
        if not np.isfinite(states[:, t + 1]).all():
            raise ValueError(
                f"the state diverged (NaN or infinity) at step {t + 1}; use a smaller dt."
            )
    return states, actions
