"""A point in R^Q moving on planes or a sphere: problems whose number of constraints the
data identify (or, with ``task="fixed"`` or ``task="none"``, do not).

Notation (Lin & Howard, §2) and variable names::

    x ∈ R^Q                    X        position of the point (state)
    u = ẋ ∈ R^Q                U        its velocity (action)
    a(x) ∈ R^S                 -        constrained coordinates of x
    A(x) = ∂a/∂x               A        constraint matrix, S × Q, orthonormal rows
    a* ∈ R^S                   targets  task target, one per trajectory
    b = k (a* − a(x))          b        task-space attractor with gain k
    π(x) = −c (x − p) + ω Ω (x − p)   Pi   null-space policy: attractor to p plus a rotation
    u = A⁺ b + N π             U        N = I − A⁺A

Surfaces
--------
* ``"plane"``: S planes with orthonormal normals (a random tilt), a(x) = A x and A constant;
  ``n_constraints=1`` is the tilted plane, more are several planes at once, and 0 leaves
  the point free (u = π, true S = 0).
* ``"sphere"``: a(x) = ‖x‖, the distance from the origin, so A(x) = xᵀ/‖x‖ (the radial unit
  vector) depends on the state.

Task part
---------
* ``"per_trajectory"`` (default): a* is drawn for each trajectory, so b varies between
  demonstrations through the same states, as the paper assumes (§3): S is identifiable.
* ``"fixed"``: one a* for all trajectories, so b is a fixed function of the state and u
  is one smooth field u(x); eq. (5) ``learn-uns`` is then minimised by ũ_ns = u and the task
  part cannot be told from the null-space part.
* ``"none"``: b = 0 (u = N π), so eq. (9) ``learn-n-with-tasks`` has no task term to reward a
  constraint.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np

from .._validation import check_positive_int, check_positive_real, make_rng
from ._dataset import ConstrainedDataset
from ._projection import constrained_action

__all__ = ["SURFACES", "TASK_MODES", "make_point_on_surface"]

#: Surfaces accepted by :func:`make_point_on_surface`.
SURFACES = ("plane", "sphere")
#: How the task target is drawn (see the module docstring).
TASK_MODES = ("per_trajectory", "fixed", "none")

_ATTRACTION = 1.0
_ROTATION = 2.0


def _check_choice(value: object, name: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}.")
    return value


def _orthonormal_rows(rng: np.random.Generator, n_rows: int, n_columns: int) -> np.ndarray:
    """n_rows random orthonormal rows of length n_columns (uniform on the Stiefel manifold)."""
    q, r = np.linalg.qr(rng.standard_normal((n_columns, n_rows)))
    return (q * np.sign(np.diag(r))).T


def make_point_on_surface(
    n_trajectories: int = 30,
    n_action: int = 3,
    surface: str = "plane",
    *,
    n_constraints: int = 1,
    task: str = "per_trajectory",
    n_steps: int = 40,
    dt: float = 0.05,
    gain: float = 1.0,
    random_state: None | int | np.random.Generator = None,
) -> ConstrainedDataset:
    """Trajectories of a point x ∈ R^Q held on planes or a sphere (see the module docstring).

    Each trajectory starts at a random state and takes ``n_steps`` Euler steps
    x ← x + dt · u(x) under u = A⁺ b + N π; the rows of the result are the visited states
    and their actions, trajectory by trajectory, in time order.

    Parameters
    ----------
    n_trajectories : int, default=30
        Number of trajectories, at least 1.
    n_action : int, default=3
        Q, the dimension of x and u, at least 2.
    surface : {"plane", "sphere"}, default="plane"
        Constraint: ``n_constraints`` planes (constant A) or a sphere about the origin
        (A(x) = xᵀ/‖x‖).
    n_constraints : int, default=1
        S, the number of planes, from 0 to Q − 1 (0: no constraint, the point moves
        freely with u = π); must be 1 for ``"sphere"``.
    task : {"per_trajectory", "fixed", "none"}, default="per_trajectory"
        How the target a* of b = k (a* − a(x)) is drawn: per trajectory (S identifiable),
        once for all trajectories (b a fixed function of x), or not at all (b = 0).
    n_steps : int, default=40
        Samples per trajectory.
    dt : float, default=0.05
        Euler time step in seconds.
    gain : float, default=1.0
        k, the gain of the task-space attractor, in 1/s.
    random_state : None, int or numpy.random.Generator, optional
        Seed or generator for reproducible data.

    Returns
    -------
    dataset : ConstrainedDataset
        ``X``, ``U``, ``U_ts``, ``U_ns``, ``Pi`` of shape (n_trajectories · n_steps, Q),
        ``A`` of shape (n, S, Q), ``b`` of shape (n, S), ``N`` of shape (n, Q, Q) and
        ``trajectory`` of shape (n,). ``info`` holds ``system``, ``surface``, ``task``,
        ``normals`` (S × Q, planes only), ``targets`` (n_trajectories × S), the policy's
        ``attractor`` p and ``rotation`` Ω, ``gain`` and ``dt``.

    Raises
    ------
    ValueError
        On a parameter outside the ranges above.

    Examples
    --------
    >>> data = make_point_on_surface(10, 4, "plane", n_constraints=2, random_state=0)
    >>> data.X.shape, data.A.shape
    ((400, 4), (400, 2, 4))
    """
    n_trajectories = check_positive_int(n_trajectories, "n_trajectories")
    n_steps = check_positive_int(n_steps, "n_steps")
    if isinstance(n_action, bool) or not isinstance(n_action, Integral) or n_action < 2:
        raise ValueError(f"n_action must be an integer >= 2, got {n_action!r}.")
    n_action = int(n_action)
    surface = _check_choice(surface, "surface", SURFACES)
    task = _check_choice(task, "task", TASK_MODES)
    bottom, top = (1, 1) if surface == "sphere" else (0, n_action - 1)
    if (
        isinstance(n_constraints, bool)
        or not isinstance(n_constraints, Integral)
        or not bottom <= n_constraints <= top
    ):
        raise ValueError(
            f"n_constraints must be an integer from {bottom} to {top} for surface={surface!r} and "
            f"n_action={n_action}, got {n_constraints!r}."
        )
    n_constraints = int(n_constraints)
    dt = check_positive_real(dt, "dt")
    gain = check_positive_real(gain, "gain")
    rng = make_rng(random_state, stream="data")

    attractor = rng.uniform(-1.0, 1.0, n_action)
    skew = rng.standard_normal((n_action, n_action))
    skew = skew - skew.T
    rotation = skew / np.linalg.norm(skew, 2)
    if surface == "plane":
        normals = _orthonormal_rows(rng, n_constraints, n_action)
        starts = rng.uniform(-1.0, 1.0, (n_trajectories, n_action))
        low, high = -1.0, 1.0
    else:
        normals = None
        directions = rng.standard_normal((n_trajectories, n_action))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        starts = directions * rng.uniform(0.5, 1.5, (n_trajectories, 1))
        low, high = 0.5, 1.5
    if task == "per_trajectory":
        targets = rng.uniform(low, high, (n_trajectories, n_constraints))
    else:
        targets = np.broadcast_to(
            rng.uniform(low, high, n_constraints), (n_trajectories, n_constraints)
        ).copy()

    def constraint(x):
        """A(x) (m, S, Q) and a(x) (m, S) at the current states of all trajectories."""
        if normals is not None:
            return np.broadcast_to(normals, (len(x), *normals.shape)), x @ normals.T
        radius = np.linalg.norm(x, axis=1, keepdims=True)
        return (x / radius)[:, None, :], radius

    shape = (n_steps, n_trajectories)
    X = np.zeros((*shape, n_action))
    U, U_ts, U_ns, Pi = (np.zeros_like(X) for _ in range(4))
    A = np.zeros((*shape, n_constraints, n_action))
    b = np.zeros((*shape, n_constraints))
    N = np.zeros((*shape, n_action, n_action))
    x = starts
    for t in range(n_steps):  # the trajectories advance together, one step at a time
        A_t, a_t = constraint(x)
        b_t = np.zeros_like(a_t) if task == "none" else gain * (targets - a_t)
        offset = x - attractor
        pi_t = -_ATTRACTION * offset + _ROTATION * offset @ rotation.T
        U[t], U_ts[t], U_ns[t], N[t] = constrained_action(A_t, b_t, pi_t)
        X[t], A[t], b[t], Pi[t] = x, A_t, b_t, pi_t
        x = x + dt * U[t]

    def rows(values):
        """(n_steps, n_trajectories, ...) → trajectory-major rows (n, ...)."""
        return np.swapaxes(values, 0, 1).reshape(n_trajectories * n_steps, *values.shape[2:])

    info = {
        "system": "point_on_surface",
        "surface": surface,
        "task": task,
        "normals": normals,
        "targets": targets,
        "attractor": attractor,
        "rotation": rotation,
        "gain": gain,
        "dt": dt,
    }
    return ConstrainedDataset(
        X=rows(X),
        U=rows(U),
        U_ts=rows(U_ts),
        U_ns=rows(U_ns),
        Pi=rows(Pi),
        A=rows(A),
        b=rows(b),
        N=rows(N),
        trajectory=np.repeat(np.arange(n_trajectories), n_steps),
        info=info,
    )
