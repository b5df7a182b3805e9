"""Planar three-link arm under operational-space constraints (paper §4.3).

Notation (Lin & Howard, §3.4 and §4.3) and variable names::

    x = q ∈ R³                 X, q      joint angles
    u = q̇ ∈ R³                 U         joint velocities
    r = (r_x, r_z, r_θ)        r         end-effector position and orientation
    J(q) = ∂r/∂q               jacobian  manipulator Jacobian, 3×3
    Λ                          selection 3×3 selection matrix (zero row = free coordinate)
    Λ_S                        rows      its S non-zero rows, S×3
    A = Λ_S J                  A         constraint matrix, S×3
    b = K Λ_S (r* − r)         b         task-space attractor with gain K
    π = −(q − q*), q* = 0      Pi        null-space policy
    u = A⁺ b + N π             U         with N = I − A⁺A

Choices the paper leaves open
-----------------------------
* Link lengths (1, 1, 1): every target with r*_x ∈ [−1, 1], r*_z ∈ [0, 2],
  r*_θ ∈ [0, π] is then reachable for all three constraints (distance ≤ √5 < 3
  for (x, z); wrist coordinate ≤ 2 = l₁ + l₂ for (x, θ) and (z, θ)), so the
  paper's rejection step is implemented but never triggers with the defaults.
* Gain K = 1 s⁻¹ and time step dt = 0.05 s: in the constrained coordinates the
  closed loop is ṙ_S = −K (r_S − r*_S), so 50 Euler steps cover 2.5 time
  constants and a trajectory ends with 8 % of its task error left. The paper
  gives no dt, and the images of its Fig. 7 are not in our copy; its text says
  only that each trajectory of 50 steps tracks a target. 0.05 s keeps the arm
  moving towards its target over the whole trajectory, and it is the step of
  the 50-trajectory, 50-step arm data of the authors' CCL library. With 0.1 s
  the last 25 samples of each trajectory lie within 8 % of the target, where
  u_ts ≈ 0 and a sample says little about the constraint; ``cclearn reproduce
  arm-dt0.1`` measures Table 2 at that step too.
* r_θ = q₁ + q₂ + q₃ is not wrapped and r*_θ − r_θ is a plain difference:
  targets lie in [0, π] and the start states have r_θ ≈ 90°–120°, so the arm
  never needs to go round.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_matrix_rows, check_positive_int, check_positive_real, make_rng
from ._dataset import ConstrainedDataset
from ._projection import constrained_action

__all__ = [
    "DEFAULT_DT",
    "DEFAULT_GAIN",
    "DEFAULT_LENGTHS",
    "SELECTION_MATRICES",
    "ThreeLinkArm",
    "make_arm",
    "rollout",
    "selection_rows",
]

#: Link lengths of the default arm.
DEFAULT_LENGTHS = (1.0, 1.0, 1.0)
#: Euler time step in seconds (see the module notes for the choice).
DEFAULT_DT = 0.05
#: Gain K of the task-space attractor, in 1/s.
DEFAULT_GAIN = 1.0

_START_LOW_DEG = np.array([0.0, 90.0, 0.0])
_START_HIGH_DEG = np.array([10.0, 100.0, 10.0])
_TARGET_LOW = np.array([-1.0, 0.0, 0.0])
_TARGET_HIGH = np.array([1.0, 2.0, np.pi])
_MAX_TARGET_ROUNDS = 1000


def _read_only(matrix: list[list[float]]) -> NDArray[np.float64]:
    array = np.array(matrix, dtype=np.float64)
    array.flags.writeable = False
    return array


#: Selection matrices Λ of §4.3 (read-only 3×3 arrays over (r_x, r_z, r_θ)).
SELECTION_MATRICES: dict[str, NDArray[np.float64]] = {
    "xz": _read_only([[1, 0, 0], [0, 1, 0], [0, 0, 0]]),
    "xtheta": _read_only([[1, 0, 0], [0, 0, 0], [0, 0, 1]]),
    "ztheta": _read_only([[0, 0, 0], [0, 1, 0], [0, 0, 1]]),
}


def _selection_matrix(constraint: str | ArrayLike) -> NDArray[np.float64]:
    if isinstance(constraint, str):
        if constraint not in SELECTION_MATRICES:
            raise ValueError(
                f"constraint must be one of {tuple(SELECTION_MATRICES)}, got {constraint!r}."
            )
        return np.array(SELECTION_MATRICES[constraint])
    matrix = np.array(constraint, dtype=np.float64)
    if matrix.shape != (3, 3):
        raise ValueError(f"a selection matrix must have shape (3, 3), got {matrix.shape}.")
    return matrix


def selection_rows(constraint: str | ArrayLike) -> NDArray[np.float64]:
    """Return the S non-zero rows Λ_S of a selection matrix.

    Parameters
    ----------
    constraint : str or array-like of shape (3, 3)
        A key of :data:`SELECTION_MATRICES` or a selection matrix Λ.

    Returns
    -------
    rows : ndarray of shape (n_constraints, 3)
        ``Λ`` without its all-zero rows, e.g. ``[[1, 0, 0], [0, 1, 0]]`` for "xz".
    """
    matrix = _selection_matrix(constraint)
    return matrix[np.any(matrix != 0, axis=1)]


class ThreeLinkArm:
    """Kinematics of a planar arm with three revolute joints.

    Parameters
    ----------
    lengths : tuple of 3 floats, default=(1.0, 1.0, 1.0)
        Link lengths l₁, l₂, l₃ (positive). With the default, every target of
        §4.3 is reachable (see the module docstring).

    Notes
    -----
    With cumulative angles φ_i = q₁ + … + q_i, the end effector is
    ``r_x = Σ l_i cos φ_i``, ``r_z = Σ l_i sin φ_i``, ``r_θ = φ₃``.
    """

    def __init__(self, lengths: ArrayLike = DEFAULT_LENGTHS) -> None:
        lengths = np.array(lengths, dtype=np.float64)
        if lengths.shape != (3,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise ValueError(f"lengths must be 3 finite positive numbers, got {lengths!r}.")
        lengths.flags.writeable = False
        self.lengths = lengths

    def __repr__(self) -> str:
        return f"ThreeLinkArm(lengths={tuple(float(length) for length in self.lengths)})"

    def _link_terms(self, q: ArrayLike) -> tuple[NDArray, NDArray, NDArray, bool]:
        """Return l_i cos φ_i and l_i sin φ_i (n, 3), φ₃ (n,), and whether q was one state."""
        q, was_single = check_matrix_rows(q, 3, "q")
        cumulative = np.cumsum(q, axis=1)
        terms = (self.lengths * np.cos(cumulative), self.lengths * np.sin(cumulative))
        return terms[0], terms[1], cumulative[:, -1], was_single

    def forward_kinematics(self, q: ArrayLike) -> NDArray[np.float64]:
        """End-effector pose ``r = (r_x, r_z, r_θ)``.

        Parameters
        ----------
        q : array-like of shape (n_samples, 3) or (3,)
            Joint angles in radians.

        Returns
        -------
        r : ndarray of shape (n_samples, 3) or (3,)
            Pose; a single state gives a single pose. ``r_θ = q₁ + q₂ + q₃``
            is not wrapped.
        """
        cos_terms, sin_terms, orientation, was_single = self._link_terms(q)
        r = np.stack([cos_terms.sum(axis=1), sin_terms.sum(axis=1), orientation], axis=1)
        return r[0] if was_single else r

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Analytic manipulator Jacobian ``J = ∂r/∂q``.

        ``∂r_x/∂q_j = −Σ_{i≥j} l_i sin φ_i``, ``∂r_z/∂q_j = Σ_{i≥j} l_i cos φ_i``,
        ``∂r_θ/∂q_j = 1``.

        Parameters
        ----------
        q : array-like of shape (n_samples, 3) or (3,)
            Joint angles in radians.

        Returns
        -------
        J : ndarray of shape (n_samples, 3, 3) or (3, 3)
            Rows (r_x, r_z, r_θ), columns (q₁, q₂, q₃).
        """
        cos_terms, sin_terms, _, was_single = self._link_terms(q)
        # Joint j moves every link i >= j, hence the reversed cumulative sums.
        tail_cos = np.cumsum(cos_terms[:, ::-1], axis=1)[:, ::-1]
        tail_sin = np.cumsum(sin_terms[:, ::-1], axis=1)[:, ::-1]
        J = np.stack([-tail_sin, tail_cos, np.ones_like(tail_cos)], axis=1)
        return J[0] if was_single else J

    def is_reachable(self, targets: ArrayLike, constraint: str | ArrayLike) -> NDArray[np.bool_]:
        """Whether the constrained coordinates of each target have an IK solution.

        Parameters
        ----------
        targets : array-like of shape (n_targets, 3)
            Target poses r*; coordinates that ``constraint`` leaves free are ignored.
        constraint : {"xz", "xtheta", "ztheta"} or array-like of shape (3, 3)
            Constrained coordinates.

        Returns
        -------
        reachable : ndarray of shape (n_targets,), bool
        """
        targets, _ = check_matrix_rows(targets, 3, "targets")
        mask = np.any(_selection_matrix(constraint) != 0, axis=0)
        l1, l2, l3 = self.lengths
        if mask.tolist() == [True, True, False]:
            # Orientation free: the reachable set is an annulus.
            distance = np.hypot(targets[:, 0], targets[:, 1])
            inner = max(0.0, 2.0 * self.lengths.max() - self.lengths.sum())
            return (distance >= inner) & (distance <= self.lengths.sum())
        if mask.tolist() == [True, False, True]:
            # The wrist x = r_x − l₃ cos r_θ needs some z in the two-link annulus.
            return np.abs(targets[:, 0] - l3 * np.cos(targets[:, 2])) <= l1 + l2
        if mask.tolist() == [False, True, True]:
            return np.abs(targets[:, 1] - l3 * np.sin(targets[:, 2])) <= l1 + l2
        raise ValueError(
            "reachability is implemented for the constraints "
            f"{tuple(SELECTION_MATRICES)} only, got constrained coordinates {mask.tolist()}."
        )


def _integrate(
    q0: NDArray[np.float64],
    n_steps: int,
    dt: float,
    step: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], ...]],
) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
    """Euler-integrate ``q ← q + dt·u`` where ``step(q)`` returns ``(u, *extras)``.

    Returns the states of shape (n_traj, n_steps + 1, 3) and, for ``u`` and each
    extra, an array with the time axis inserted after the trajectory axis.
    """
    states = np.empty((q0.shape[0], n_steps + 1, q0.shape[1]))
    states[:, 0] = q0
    records: list[list[NDArray[np.float64]]] = []
    for t in range(n_steps):
        outputs = step(states[:, t].copy())
        records.append(list(outputs))
        states[:, t + 1] = states[:, t] + dt * outputs[0]
    stacked = [np.stack(column, axis=1) for column in zip(*records, strict=True)]
    return states, stacked


def _checked_output(value: ArrayLike, shape: tuple[int, ...], name: str) -> NDArray:
    value = np.asarray(value, dtype=np.float64)
    if value.shape != shape:
        raise ValueError(f"{name}(q) must return shape {shape}, got {value.shape}.")
    return value


def rollout(
    q0: ArrayLike,
    n_steps: int,
    *,
    projection: Callable[[NDArray[np.float64]], ArrayLike],
    task_velocity: Callable[[NDArray[np.float64]], ArrayLike],
    policy: Callable[[NDArray[np.float64]], ArrayLike],
    dt: float = DEFAULT_DT,
    arm: ThreeLinkArm | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Simulate trajectories under a given (e.g. learnt) null-space projection.

    The action is ``u = (I − N) J⁺ ṙ_des + N π`` and states follow
    ``q ← q + dt·u``. For the true ``N = I − (ΛJ)⁺(ΛJ)`` and invertible ``J``,
    ``(I − N) J⁻¹ ṙ_des = (ΛJ)⁺ΛJ J⁻¹ ṙ_des = (ΛJ)⁺ Λ ṙ_des``, the paper's
    task-space term; so any learnt projection can be plugged in, however its
    constraint matrix is represented.

    Parameters
    ----------
    q0 : array-like of shape (n_trajectories, 3) or (3,)
        Start states; a single state is one trajectory.
    n_steps : int
        Number of Euler steps.
    projection : callable
        ``projection(q)`` with q of shape (n_trajectories, 3) returns N(q) of
        shape (n_trajectories, 3, 3).
    task_velocity : callable
        ``task_velocity(q)`` returns the desired end-effector velocity ṙ_des of
        shape (n_trajectories, 3), e.g. ``K (r* − r)``.
    policy : callable
        ``policy(q)`` returns the null-space policy π of shape (n_trajectories, 3).
    dt : float, default=0.05
        Time step in seconds.
    arm : ThreeLinkArm, optional
        Kinematics for J; ``ThreeLinkArm()`` if not given.

    Returns
    -------
    states : ndarray of shape (n_trajectories, n_steps + 1, 3)
        Joint angles, including the start state.
    actions : ndarray of shape (n_trajectories, n_steps, 3)
        Joint velocities applied at each step.
    """
    q0, _ = check_matrix_rows(q0, 3, "q0")
    n_steps = check_positive_int(n_steps, "n_steps")
    dt = check_positive_real(dt, "dt")
    arm = ThreeLinkArm() if arm is None else arm
    n_trajectories = q0.shape[0]

    def step(q: NDArray[np.float64]) -> tuple[NDArray[np.float64]]:
        N = _checked_output(projection(q.copy()), (n_trajectories, 3, 3), "projection")
        r_dot = _checked_output(task_velocity(q.copy()), (n_trajectories, 3), "task_velocity")
        Pi = _checked_output(policy(q.copy()), (n_trajectories, 3), "policy")
        # pinv rather than inv: stays finite if a trajectory passes a singular J.
        joint_velocity = np.einsum("nij,nj->ni", np.linalg.pinv(arm.jacobian(q)), r_dot)
        u = joint_velocity - np.einsum("nij,nj->ni", N, joint_velocity - Pi)
        return (u,)

    states, (actions,) = _integrate(q0, n_steps, dt, step)
    return states, actions


def _draw_targets(
    rng: np.random.Generator, n_trajectories: int, arm: ThreeLinkArm, constraint: str
) -> NDArray[np.float64]:
    targets = rng.uniform(_TARGET_LOW, _TARGET_HIGH, size=(n_trajectories, 3))
    for _ in range(_MAX_TARGET_ROUNDS):
        rejected = ~arm.is_reachable(targets, constraint)
        if not rejected.any():
            return targets
        # Redraw only the unreachable targets, as the paper discards them.
        targets[rejected] = rng.uniform(_TARGET_LOW, _TARGET_HIGH, size=(rejected.sum(), 3))
    raise ValueError(
        f"{arm!r} reaches too few targets for constraint {constraint!r}; use longer links."
    )


def make_arm(
    constraint: str = "xz",
    n_trajectories: int = 50,
    n_steps: int = 50,
    *,
    arm: ThreeLinkArm | None = None,
    dt: float = DEFAULT_DT,
    gain: float = DEFAULT_GAIN,
    random_state: None | int | np.random.Generator = None,
) -> ConstrainedDataset:
    """Simulate constrained three-link-arm trajectories (§4.3).

    Each trajectory starts at q₁ ~ U[0°, 10°], q₂ ~ U[90°, 100°],
    q₃ ~ U[0°, 10°] and tracks a target r* with r*_x ~ U[−1, 1],
    r*_z ~ U[0, 2], r*_θ ~ U[0, π] (targets whose constrained coordinates are
    unreachable are redrawn) under ``u = A⁺ b + N π`` with ``A = Λ_S J``,
    ``b = K Λ_S (r* − r)`` and ``π = −q``.

    Parameters
    ----------
    constraint : {"xz", "xtheta", "ztheta"}, default="xz"
        Key of :data:`SELECTION_MATRICES`.
    n_trajectories : int, default=50
        Number of trajectories.
    n_steps : int, default=50
        Euler steps per trajectory; each step is one sample.
    arm : ThreeLinkArm, optional
        Kinematics; ``ThreeLinkArm()`` (unit links) if not given.
    dt : float, default=0.05
        Time step in seconds.
    gain : float, default=1.0
        Gain K of the task-space attractor in 1/s.
    random_state : None, int or numpy.random.Generator, optional
        Seed or generator for reproducible data.

    Returns
    -------
    dataset : ConstrainedDataset
        ``n_trajectories × n_steps`` samples, trajectory by trajectory in time
        order; ``X`` = q before each step, ``U`` = q̇ applied at it, ``A`` of
        shape (n_samples, S, 3). ``info`` holds ``constraint``,
        ``selection_matrix`` (3×3), ``selection_rows`` (S×3), ``targets``
        (n_trajectories, 3), ``start_states`` (n_trajectories, 3),
        ``final_states`` (n_trajectories, 3), ``dt``, ``gain``, ``lengths``,
        ``n_steps`` and ``per_sample["time_index"]``.
    """
    rows = selection_rows(constraint)
    n_trajectories = check_positive_int(n_trajectories, "n_trajectories")
    n_steps = check_positive_int(n_steps, "n_steps")
    dt = check_positive_real(dt, "dt")
    gain = check_positive_real(gain, "gain")
    arm = ThreeLinkArm() if arm is None else arm
    rng = make_rng(random_state, stream="data")

    start_states = np.deg2rad(rng.uniform(_START_LOW_DEG, _START_HIGH_DEG, (n_trajectories, 3)))
    targets = _draw_targets(rng, n_trajectories, arm, constraint)

    def step(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        A = np.einsum("sj,njk->nsk", rows, arm.jacobian(q))
        b = gain * (targets - arm.forward_kinematics(q)) @ rows.T
        U, U_ts, U_ns, N = constrained_action(A, b, -q)
        return U, U_ts, U_ns, N, A, b, -q

    states, records = _integrate(start_states, n_steps, dt, step)
    n_samples = n_trajectories * n_steps
    U, U_ts, U_ns, N, A, b, Pi = (
        record.reshape((n_samples, *record.shape[2:])) for record in records
    )
    info = {
        "system": "three_link_arm",
        "constraint": constraint,
        "selection_matrix": np.array(SELECTION_MATRICES[constraint]),
        "selection_rows": rows,
        "targets": targets,
        "start_states": start_states,
        "final_states": states[:, -1].copy(),
        "dt": dt,
        "gain": gain,
        "lengths": np.array(arm.lengths),
        "n_steps": n_steps,
        "per_sample": {"time_index": np.tile(np.arange(n_steps), n_trajectories)},
    }
    return ConstrainedDataset(
        X=states[:, :-1].reshape(n_samples, 3),
        U=U,
        U_ts=U_ts,
        U_ns=U_ns,
        Pi=Pi,
        A=A,
        b=b,
        N=N,
        trajectory=np.repeat(np.arange(n_trajectories), n_steps),
        info=info,
    )
