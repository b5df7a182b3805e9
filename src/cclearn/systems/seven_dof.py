"""A 7-joint arm under operational-space selection constraints (the 7-DOF Table 2).

The three-link protocol of :mod:`cclearn.systems.arm` (paper §4.3) carried to a real
7-joint arm, by default the KUKA LBR iiwa 14 R820 of :func:`cclearn.kinematics.iiwa14`
(the successor of the KUKA LWR), the Franka Panda on request.

Notation and variable names::

    x = q ∈ R⁷                 X, q      joint angles
    u = q̇ ∈ R⁷                 U         joint velocities
    J(q) ∈ R^{6×7}             jacobian  geometric Jacobian in the base frame, rows
                                         (v_x, v_y, v_z, ω_x, ω_y, ω_z)
    Λ_S                        rows      S rows of the 6×6 identity (the selected
                                         operational-space coordinates)
    A = Λ_S J                  A         constraint matrix, S×7
    e = (p* − p, e_o)          error     position error and orientation error
                                         e_o = ½ Σ_i r_i × r*_i (r_i, r*_i the columns of
                                         the tool rotation and of its target)
    b = K Λ_S e                b         task-space attractor with gain K
    π = −K_ns (q − q_rest) + π_lim       Pi        null-space policy with a joint-limit term
    u = A⁺ b + N π             U         with N = I − A⁺A

Choices and why
---------------
* Time step dt = 0.05 s, task gain K = 1 s⁻¹, null-space gain K_ns = 1 s⁻¹, 50 steps:
  those of the three-link arm (:data:`cclearn.systems.arm.DEFAULT_DT`), so that a
  trajectory covers 2.5 time constants of the task attractor and keeps moving towards
  its target throughout.
* Rest posture q_rest = (0°, 40°, 0°, −80°, 0°, 60°, 0°) on the iiwa: the tool points
  straight down (pitch 40° + 80° + 60° = 180°) about 0.6 m in front of the base, the
  elbow bent, every joint at least 40° from its limit; the wiping posture of a table-top
  task. On the Panda q_rest = (0°, −20°, 0°, −120°, 0°, 100°, 45°), also tool down.
* Starts q₀ ~ q_rest + U[−5°, 5°]⁷: a box 10° wide per joint, as the three-link arm's
  start box. Step 1 needs demonstrations with different targets to pass near the same
  states; in 7-D wider boxes spread 50 trajectories too thinly: measured with
  ``benchmarks/lwr_step1.py`` (three seeds, step 1 and learn Λ), a ±30° box gives
  step-1 NNCE 0.04–0.72 and S wrong in 8 of 9 fits, ±5° NNCE 0.003–0.33 and S wrong in
  4 of 9 (see ``docs/guides/arms.md``). The smaller box keeps null-space motion small
  beside the task motion (π = −K_ns (q − q_rest) is at most 5° s⁻¹ per joint at the
  start); raising K_ns to make it larger made step 1 worse, not better (same benchmark).
  Every path stays inside the joint limits and well away from singularities (tested:
  the smallest singular value of the 6 × 7 Jacobian stays above 0.05).
* Targets: p* = p(q_rest) + U[−0.15, 0.15]³ m and R* = exp([φ]ₓ) R(q_rest) with
  φ ~ U[−0.3, 0.3]³ rad, one per trajectory, so b varies between demonstrations through
  the same states (what tells a constraint from null-space motion, see
  :mod:`cclearn._constraints`). e_o is the standard small-angle orientation error
  (Siciliano et al., *Robotics*, §3.7.3), smooth everywhere, and drives R to R* when all
  three ω rows are constrained.
* Joint-limit term: for each joint within ``LIMIT_MARGIN`` (15°) of a limit,
  π_lim,i = K_lim (d_i / m)² pushing away from it (d_i the depth into the margin, m the
  margin, K_lim = 1 rad/s), zero elsewhere: the default data never enter the margin (so
  π is the plain attractor there), and starts drawn nearer a limit are pushed back.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_positive_int, check_positive_real, make_rng
from ._dataset import ConstrainedDataset
from ._projection import constrained_action

__all__ = [
    "LIMIT_MARGIN",
    "REST_POSTURES",
    "SEVEN_DOF_CONSTRAINTS",
    "joint_limit_policy",
    "make_seven_dof",
    "orientation_error",
    "seven_dof_rows",
]

#: Operational-space rows (of v_x, v_y, v_z, ω_x, ω_y, ω_z) selected by each constraint.
SEVEN_DOF_CONSTRAINTS: dict[str, tuple[int, ...]] = {
    "normal": (2,),  # S = 1: the height of the tool only
    "position": (0, 1, 2),  # S = 3: end-effector position
    "wiping": (2, 3, 4),  # S = 3: height and tilt (pressing on a table, tool upright)
    "position_yaw": (0, 1, 2, 5),  # S = 4: position and the turn about the vertical
    "position_tilt": (0, 1, 2, 3, 4),  # S = 5: position and tilt, the tool's spin free
}
#: Rest postures q_rest in degrees, by chain name (see the module notes).
REST_POSTURES: dict[str, tuple[float, ...]] = {
    "KUKA LBR iiwa 14 R820": (0.0, 40.0, 0.0, -80.0, 0.0, 60.0, 0.0),
    "Franka Emika Panda": (0.0, -20.0, 0.0, -120.0, 0.0, 100.0, 45.0),
}
#: Width of the band inside each joint limit where the joint-limit term acts, radians.
LIMIT_MARGIN = np.deg2rad(15.0)
DEFAULT_DT = 0.05
DEFAULT_GAIN = 1.0
DEFAULT_NULL_GAIN = 1.0
LIMIT_GAIN = 1.0
START_SPREAD = np.deg2rad(5.0)
POSITION_SPREAD = 0.15
ORIENTATION_SPREAD = 0.3


def seven_dof_rows(constraint: str | Sequence[int]) -> tuple[int, ...]:
    """The operational-space rows a constraint selects.

    Parameters
    ----------
    constraint : str or sequence of int
        A key of :data:`SEVEN_DOF_CONSTRAINTS`, or distinct rows in 0..5.

    Returns
    -------
    rows : tuple of int
    """
    if isinstance(constraint, str):
        if constraint not in SEVEN_DOF_CONSTRAINTS:
            raise ValueError(
                f"constraint must be one of {tuple(SEVEN_DOF_CONSTRAINTS)} or a sequence of "
                f"rows in 0..5, got {constraint!r}."
            )
        return SEVEN_DOF_CONSTRAINTS[constraint]
    rows = tuple(int(row) for row in constraint)
    if len(rows) != len(set(rows)) or any(row < 0 or row > 5 for row in rows):
        raise ValueError(f"rows must be distinct integers in 0..5, got {constraint!r}.")
    return rows


def orientation_error(rotation: ArrayLike, target: ArrayLike) -> NDArray[np.float64]:
    """Small-angle orientation error ``e_o = ½ Σ_i r_i × r*_i`` in the base frame.

    Parameters
    ----------
    rotation, target : array-like of shape (n, 3, 3)
        Current and target rotations (columns r_i, r*_i).

    Returns
    -------
    e_o : ndarray of shape (n, 3)
        ``sin(θ) k`` for the rotation R* Rᵀ = exp(θ [k]ₓ): an angular velocity ω = K e_o
        turns R towards R*.
    """
    rotation = np.asarray(rotation, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    return 0.5 * np.cross(rotation, target, axis=1).sum(axis=2)


def joint_limit_policy(q: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """The joint-limit term π_lim of the null-space policy (module notes).

    Parameters
    ----------
    q : array-like of shape (n, n_joints)
    lower, upper : array-like of shape (n_joints,)

    Returns
    -------
    ndarray of shape (n, n_joints)
        ``K_lim ((d_low / m)² − (d_up / m)²)``, d the depth into the band of width
        m = :data:`LIMIT_MARGIN` inside each limit; zero outside the bands.
    """
    q = np.asarray(q, dtype=np.float64)
    below = np.clip(np.asarray(lower) + LIMIT_MARGIN - q, 0.0, None) / LIMIT_MARGIN
    above = np.clip(q - (np.asarray(upper) - LIMIT_MARGIN), 0.0, None) / LIMIT_MARGIN
    return LIMIT_GAIN * (below**2 - above**2)


def _rotations(vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp([φ]ₓ) for rotation vectors φ of shape (n, 3), by Rodrigues' formula."""
    angle = np.linalg.norm(vectors, axis=1)
    axis = vectors / np.where(angle > 0, angle, 1.0)[:, None]
    K = np.zeros((len(vectors), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K -= np.swapaxes(K, 1, 2)
    sin, cos = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + sin * K + (1.0 - cos) * K @ K


def make_seven_dof(
    constraint: str | Sequence[int] = "position",
    n_trajectories: int = 50,
    n_steps: int = 50,
    *,
    arm=None,
    rest: ArrayLike | None = None,
    dt: float = DEFAULT_DT,
    gain: float = DEFAULT_GAIN,
    null_gain: float = DEFAULT_NULL_GAIN,
    start_spread: float = START_SPREAD,
    start_centre: ArrayLike | None = None,
    random_state: None | int | np.random.Generator = None,
) -> ConstrainedDataset:
    """Simulate constrained trajectories of a 7-joint arm (module notes for the choices).

    Each trajectory starts at q₀ ~ q_rest + U[−spread, spread]⁷ (clipped to the joint
    limits less :data:`LIMIT_MARGIN`) and tracks a target pose of its own in the selected
    coordinates under ``u = A⁺ b + N π`` with ``A = Λ_S J(q)``, ``b = K Λ_S e`` and
    ``π = −K_ns (q − q_rest) + π_lim(q)``; ``q ← q + dt u``.

    Parameters
    ----------
    constraint : str or sequence of int, default="position"
        A key of :data:`SEVEN_DOF_CONSTRAINTS` or the selected rows (0..5 for v_x, v_y,
        v_z, ω_x, ω_y, ω_z).
    n_trajectories : int, default=50
    n_steps : int, default=50
        Euler steps per trajectory; each step is one sample.
    arm : cclearn.kinematics.SerialChain, optional
        A 7-joint chain; :func:`cclearn.kinematics.iiwa14` if not given.
    rest : array-like of shape (7,), optional
        q_rest in radians; by default that of :data:`REST_POSTURES` for the arm.
    dt : float, default=0.05
        Time step in seconds.
    gain : float, default=1.0
        Task gain K in 1/s.
    null_gain : float, default=1.0
        Gain K_ns of the rest-posture attractor in 1/s.
    start_spread : float, default=5° (in radians)
        Half-width of the box of start states.
    start_centre : array-like of shape (7,), optional
        Centre of the box of start states; q_rest if not given.
    random_state : None, int or numpy.random.Generator, optional

    Returns
    -------
    dataset : ConstrainedDataset
        ``n_trajectories × n_steps`` samples in time order; ``A`` of shape
        (n_samples, S, 7). ``info`` holds ``constraint``, ``rows``, ``arm`` (its name),
        ``rest``, ``targets`` (n_trajectories, 4, 4), ``start_states``, ``final_states``,
        ``dt``, ``gain``, ``null_gain``, ``n_steps`` and ``per_sample["time_index"]``.
    """
    from ..kinematics import iiwa14

    rows = seven_dof_rows(constraint)
    n_trajectories = check_positive_int(n_trajectories, "n_trajectories")
    n_steps = check_positive_int(n_steps, "n_steps")
    dt = check_positive_real(dt, "dt")
    gain = check_positive_real(gain, "gain")
    null_gain = check_positive_real(null_gain, "null_gain")
    start_spread = check_positive_real(start_spread, "start_spread")
    arm = iiwa14() if arm is None else arm
    if getattr(arm, "n_joints", None) != 7:
        raise ValueError(f"arm must be a 7-joint SerialChain, got {arm!r}.")
    if rest is None:
        if arm.name not in REST_POSTURES:
            raise ValueError(
                f"no default rest posture for {arm.name!r}; pass rest (7 angles in radians)."
            )
        rest = np.deg2rad(REST_POSTURES[arm.name])
    rest = np.array(rest, dtype=np.float64)
    if rest.shape != (7,) or not arm.within_limits(rest)[0]:
        raise ValueError(f"rest must be 7 joint angles within the limits, got {rest!r}.")
    rng = make_rng(random_state, stream="data")
    selection = np.eye(6)[list(rows)]

    centre = rest if start_centre is None else np.array(start_centre, dtype=np.float64)
    if centre.shape != (7,):
        raise ValueError(f"start_centre must be 7 joint angles, got shape {centre.shape}.")
    low = np.maximum(centre - start_spread, arm.lower + LIMIT_MARGIN)
    high = np.minimum(centre + start_spread, arm.upper - LIMIT_MARGIN)
    start_states = rng.uniform(low, high, size=(n_trajectories, 7))
    home = arm.forward_kinematics(rest)
    targets = np.tile(home, (n_trajectories, 1, 1))
    targets[:, :3, 3] += rng.uniform(-POSITION_SPREAD, POSITION_SPREAD, (n_trajectories, 3))
    turns = rng.uniform(-ORIENTATION_SPREAD, ORIENTATION_SPREAD, (n_trajectories, 3))
    targets[:, :3, :3] = _rotations(turns) @ home[:3, :3]

    states = np.empty((n_trajectories, n_steps + 1, 7))
    states[:, 0] = start_states
    records = []
    for t in range(n_steps):
        q = states[:, t]
        pose = arm.forward_kinematics(q)
        error = np.concatenate(
            [
                targets[:, :3, 3] - pose[:, :3, 3],
                orientation_error(pose[:, :3, :3], targets[:, :3, :3]),
            ],
            axis=1,
        )
        A = np.einsum("sj,njk->nsk", selection, arm.jacobian(q))
        b = gain * error @ selection.T
        Pi = -null_gain * (q - rest) + joint_limit_policy(q, arm.lower, arm.upper)
        U, U_ts, U_ns, N = constrained_action(A, b, Pi)
        records.append((U, U_ts, U_ns, N, A, b, Pi))
        states[:, t + 1] = q + dt * U
    n_samples = n_trajectories * n_steps
    U, U_ts, U_ns, N, A, b, Pi = (
        np.stack(column, axis=1).reshape((n_samples, *column[0].shape[1:]))
        for column in zip(*records, strict=True)
    )
    info = {
        "system": "seven_dof_arm",
        "constraint": constraint if isinstance(constraint, str) else list(rows),
        "rows": rows,
        "arm": arm.name,
        "rest": rest,
        "targets": targets,
        "start_states": start_states,
        "final_states": states[:, -1].copy(),
        "dt": dt,
        "gain": gain,
        "null_gain": null_gain,
        "n_steps": n_steps,
        "per_sample": {"time_index": np.tile(np.arange(n_steps), n_trajectories)},
    }
    return ConstrainedDataset(
        X=states[:, :-1].reshape(n_samples, 7),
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
