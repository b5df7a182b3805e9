"""Wiping tables with a 7-joint arm (the paper's motivation, §2), with ground truth.

A KUKA LBR iiwa 14 (:func:`cclearn.kinematics.iiwa14`) holds a short tool and wipes circles
on a flat table, the tool tip on the table and the tool axis along the table's normal.
The same wiping behaviour π(q) is shown on tables at several tilts; each table is one
constraint on the joint velocities.

Notation (Lin & Howard, eq. 1-4) and variable names::

    x = q ∈ R⁷                    X, q          joint angles
    u = q̇ ∈ R⁷                    U             joint velocities
    p(q), a(q)                    tip, axis     tool-tip position, tool axis (unit), base frame
    J(q) ∈ R^{6×7}                jacobian      geometric Jacobian of the tool tip
                                                (rows v_x, v_y, v_z, ω_x, ω_y, ω_z)
    table: point c, normal n      Table         n = R_x(roll) R_y(pitch) e_z, tangents t₁, t₂
    Λ = [[nᵀ, 0], [0, t₁ᵀ],       selection     3 × 6: normal tip velocity, angular velocity
         [0, t₂ᵀ]]                              about the two in-table axes
    A(q) = Λ J(q)                 A             3 × 7 constraint
    b = K [−(nᵀ(p − c) − δ),      b             attractor onto the table (offset δ) with
           t₁ᵀ(a × a*), t₂ᵀ(a × a*)]            the tool axis towards a* ≈ −n
    π(q) = J⁺ [v(p); ω(q)]        policy        the wiping behaviour (below)
           + k_q (I − J⁺J)(q_rest − q)
    u = A⁺ b + N π,  N = I − A⁺A  U

Why Λ has these rows: with ω ⊥ t₁, t₂ the angular velocity is along n, which leaves an
axis a = −n unchanged (ȧ = ω × a = 0); with nᵀṗ = 0 the tip stays in the plane. The
remaining motion — sliding in the plane, turning about the normal and the arm's elbow
self-motion — is the 4-dimensional null space where π acts.

The wiping behaviour is one function of q on every table: v(p) = Ω e_z × (p − c₀) +
k_r (ρ − r) r̂ turns the tip about the vertical axis through the centre c₀ and draws it
to the radius ρ (r, r̂: distance and direction from that axis, horizontally);
ω(q) = (0, 0, k_ψ (ψ*(p) − ψ)) turns the tool about the vertical towards a yaw ψ* that
swings by ±0.5 rad (``YAW_SWING``) as the tip goes round (ψ: yaw of the tool's x axis;
without this turn the data never rotate about n, and a learner takes that direction for a
fourth constraint); the posture term keeps the elbow near a rest posture. On a table
through c₀ the constraint keeps only the in-plane part of v, so the tip goes round c₀ on
the table (an oval rather than a circle when the table is tilted). A table raised or
lowered by h cuts the axis at c₀ + h e_z: that is how a new circle centre is reached with
the same π.

The per-trajectory offset δ and axis target a* (up to 2 cm and 6° by default) make the
task part vary between demonstrations through the same states, which is what tells the
constraint from null-space motion (the paper's assumption (ii); see the data guide).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import (
    check_matrix_rows,
    check_nonnegative_float,
    check_positive_int,
    check_positive_real,
    make_rng,
)
from ..kinematics import SerialChain, iiwa14
from ..kinematics._frames import transform
from ._dataset import ConstrainedDataset
from ._projection import constrained_action

__all__ = [
    "CIRCLE_CENTRE",
    "CIRCLE_RADIUS",
    "REST_POSTURE",
    "TOOL_LENGTH",
    "WIPING_DT",
    "Table",
    "WipingArm",
    "make_wiping",
]

#: Tool length in metres (tip along the flange's z axis).
TOOL_LENGTH = 0.1
#: Rest posture of the posture term, radians (tool pointing down at about (0.57, 0, 0.25)).
REST_POSTURE = (0.0, 0.6, 0.2, -1.6, -0.2, 0.9, 0.0)
#: Centre c₀ of the wiping circle (a point of the default table), metres, base frame.
CIRCLE_CENTRE = (0.6, 0.0, 0.25)
#: Radius ρ of the wiping circle, metres.
CIRCLE_RADIUS = 0.1
#: Time step, seconds (50 Hz, as the KUKA wiping data of Armesto et al. 2018).
WIPING_DT = 0.02
#: Ω (rad/s): one circle in 6 s.
ANGULAR_SPEED = 2 * np.pi / 6
RADIAL_GAIN = 2.0
POSTURE_GAIN = 1.0
#: The tool turns about the vertical by up to YAW_SWING rad either side as it circles.
YAW_SWING = 0.5
YAW_GAIN = 2.0
#: K of the task part, 1/s.
TASK_GAIN = 5.0


def _rotation_xy(roll: float, pitch: float) -> NDArray[np.float64]:
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    return rx @ ry


@dataclass(frozen=True)
class Table:
    """A flat table: tilted by ``roll`` about x then ``pitch`` about y (degrees), through
    the circle centre raised by ``height`` metres.

    Attributes
    ----------
    point : ndarray of shape (3,)
        c = c₀ + height e_z, where the wiping axis meets the table.
    normal, tangents : ndarray of shape (3,) and (2, 3)
        n and (t₁, t₂), an orthonormal frame, n pointing up.
    selection : ndarray of shape (3, 6)
        Λ (module notes).
    """

    roll: float = 0.0
    pitch: float = 0.0
    height: float = 0.0

    def __post_init__(self) -> None:
        for name in ("roll", "pitch", "height"):
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.number)) or not np.isfinite(value):
                raise ValueError(f"Table.{name} must be a finite number; got {value!r}.")

    @property
    def rotation(self) -> NDArray[np.float64]:
        return _rotation_xy(np.deg2rad(self.roll), np.deg2rad(self.pitch))

    @property
    def point(self) -> NDArray[np.float64]:
        return np.asarray(CIRCLE_CENTRE, dtype=np.float64) + [0.0, 0.0, self.height]

    @property
    def normal(self) -> NDArray[np.float64]:
        return self.rotation[:, 2].copy()

    @property
    def tangents(self) -> NDArray[np.float64]:
        return self.rotation[:, :2].T.copy()

    @property
    def selection(self) -> NDArray[np.float64]:
        rows = np.zeros((3, 6))
        rows[0, :3] = self.normal
        rows[1:, 3:] = self.tangents
        return rows

    def label(self) -> str:
        text = f"roll {self.roll:g}°, pitch {self.pitch:g}°"
        return text + (f", height {self.height * 100:+g} cm" if self.height else "")


def _normalise(vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


class WipingArm:
    """The iiwa 14 with a tool, its wiping policy, table constraints and rollouts.

    Parameters
    ----------
    chain : SerialChain, optional
        Default ``iiwa14(tool)`` with the tool :data:`TOOL_LENGTH` along the flange's z.
    """

    def __init__(self, chain: SerialChain | None = None) -> None:
        if chain is None:
            chain = iiwa14(tool=transform(translation=[0.0, 0.0, TOOL_LENGTH]))
        if not isinstance(chain, SerialChain) or chain.n_joints != 7:
            raise ValueError(f"chain must be a 7-joint SerialChain; got {chain!r}.")
        self.chain = chain
        self.rest = np.asarray(REST_POSTURE, dtype=np.float64)
        rest_pose = chain.forward_kinematics(self.rest)
        self._rest_yaw = float(np.arctan2(rest_pose[1, 0], rest_pose[0, 0]))

    def __repr__(self) -> str:
        return f"WipingArm({self.chain!r})"

    def tool(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Tool tips p of shape (n, 3) and unit tool axes a of shape (n, 3) at q (n, 7)."""
        q, _ = check_matrix_rows(q, 7, "q")
        poses = self.chain.forward_kinematics(q)
        return poses[:, :3, 3], poses[:, :3, 2]

    def policy(self, q: ArrayLike) -> NDArray[np.float64]:
        """The wiping behaviour π(q), shape (n, 7), for q of shape (n, 7) (module notes)."""
        q, _ = check_matrix_rows(q, 7, "q")
        J = self.chain.jacobian(q)
        poses = self.chain.forward_kinematics(q)
        tip = poses[:, :3, 3]
        offset = tip - np.asarray(CIRCLE_CENTRE)
        yaw = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
        yaw_error = self._rest_yaw + YAW_SWING * offset[:, 1] / CIRCLE_RADIUS - yaw
        offset[:, 2] = 0.0
        distance = np.linalg.norm(offset, axis=1, keepdims=True)
        radial = offset / np.maximum(distance, 1e-9)
        twist = np.zeros((q.shape[0], 6))
        twist[:, :3] = ANGULAR_SPEED * np.cross([0.0, 0.0, 1.0], offset)
        twist[:, :3] += RADIAL_GAIN * (CIRCLE_RADIUS - distance) * radial
        twist[:, 5] = YAW_GAIN * np.arctan2(np.sin(yaw_error), np.cos(yaw_error))
        J_pinv = np.linalg.pinv(J)
        posture = POSTURE_GAIN * (self.rest - q)
        posture -= np.einsum("nij,njk,nk->ni", J_pinv, J, posture)
        return np.einsum("nij,nj->ni", J_pinv, twist) + posture

    def constraint(self, q: NDArray[np.float64], table: Table) -> NDArray[np.float64]:
        """A(q) = Λ J(q), shape (n, 3, 7)."""
        return np.einsum("sj,njk->nsk", table.selection, self.chain.jacobian(q))

    def task(
        self,
        q: NDArray[np.float64],
        table: Table,
        offsets: NDArray[np.float64] | float = 0.0,
        axis_targets: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """b(q) of shape (n, 3): onto the table at ``offsets`` (n,) along n, the tool axis
        towards ``axis_targets`` (n, 3) (default −n)."""
        tip, axis = self.tool(q)
        if axis_targets is None:
            axis_targets = -table.normal
        error = np.cross(axis, axis_targets)
        b = np.empty((q.shape[0], 3))
        b[:, 0] = -((tip - table.point) @ table.normal - offsets)
        b[:, 1:] = error @ table.tangents.T
        return TASK_GAIN * b

    def projection(self, table: Table) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
        """q ↦ N(q) = I − A⁺A under ``table``, shape (n, 7, 7)."""

        def projection(q: NDArray[np.float64]) -> NDArray[np.float64]:
            A = self.constraint(q, table)
            return np.eye(7) - np.linalg.pinv(A) @ A

        return projection

    def place(
        self, tips: ArrayLike, axes: ArrayLike, *, n_iterations: int = 60
    ) -> NDArray[np.float64]:
        """Joint angles (n, 7) with the tool tip at ``tips`` (n, 3) and its axis along the
        unit vectors ``axes`` (n, 3): Newton steps with J⁺ from the rest posture, pulled
        towards it in the self-motion (inverse kinematics for the start states; within
        1e-8 m and rad for the targets used here, which lie near the rest posture)."""
        tips, _ = check_matrix_rows(tips, 3, "tips")
        axes, _ = check_matrix_rows(axes, 3, "axes")
        if axes.shape != tips.shape:
            raise ValueError(
                f"tips and axes must have the same shape (n, 3); got {tips.shape} and "
                f"{axes.shape}."
            )
        axes = _normalise(axes)
        q = np.tile(self.rest, (tips.shape[0], 1))
        for _ in range(n_iterations):
            tip, axis = self.tool(q)
            error = np.concatenate([tips - tip, np.cross(axis, axes)], axis=1)
            J = self.chain.jacobian(q)
            J_pinv = np.linalg.pinv(J)
            posture = 0.5 * (self.rest - q)
            posture -= np.einsum("nij,njk,nk->ni", J_pinv, J, posture)
            q = q + np.einsum("nij,nj->ni", J_pinv, error) + posture
        return q

    def rollout(
        self,
        q0: ArrayLike,
        n_steps: int,
        table: Table,
        *,
        policy: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
        projection: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
        offsets: NDArray[np.float64] | float = 0.0,
        axis_targets: NDArray[np.float64] | None = None,
        dt: float = WIPING_DT,
    ) -> dict[str, NDArray[np.float64]]:
        """Euler rollouts q ← q + dt·u, u = (I − N) A⁺ b + N π, batched over trajectories.

        With the true N = I − A⁺A, (I − N) A⁺ b = A⁺ b; a learnt Ñ plugs in the same way
        (the task is given as the joint velocity A⁺ b of the known table).

        Parameters
        ----------
        q0 : array-like of shape (n_trajectories, 7)
        n_steps : int
        table : Table
            Gives A and b.
        policy : callable, optional
            q ↦ π(q), shape (n, 7); default the true :meth:`policy`.
        projection : callable, optional
            q ↦ N(q), shape (n, 7, 7); default the true one of ``table``.
        offsets, axis_targets
            As in :meth:`task`, per trajectory.
        dt : float, default=0.02

        Returns
        -------
        dict
            ``states`` (n_trajectories, n_steps + 1, 7); and per step (n_trajectories,
            n_steps, …): ``U``, ``U_ts``, ``U_ns``, ``Pi``, ``A``, ``b``, ``N``.
        """
        q0, _ = check_matrix_rows(q0, 7, "q0")
        n_steps = check_positive_int(n_steps, "n_steps")
        dt = check_positive_real(dt, "dt")
        policy = self.policy if policy is None else policy
        states = np.empty((q0.shape[0], n_steps + 1, 7))
        states[:, 0] = q0
        records: dict[str, list[NDArray[np.float64]]] = {
            key: [] for key in ("U", "U_ts", "U_ns", "Pi", "A", "b", "N")
        }
        for t in range(n_steps):
            q = states[:, t].copy()
            A = self.constraint(q, table)
            b = self.task(q, table, offsets, axis_targets)
            Pi = np.asarray(policy(q.copy()), dtype=np.float64)
            U, U_ts, U_ns, N = constrained_action(A, b, Pi)
            if projection is not None:
                N = np.asarray(projection(q.copy()), dtype=np.float64)
                U_ns = np.einsum("nij,nj->ni", N, Pi)
                U = U_ts - np.einsum("nij,nj->ni", N, U_ts) + U_ns
            for key, value in zip(records, (U, U_ts, U_ns, Pi, A, b, N), strict=True):
                records[key].append(value)
            states[:, t + 1] = q + dt * U
        out = {key: np.stack(values, axis=1) for key, values in records.items()}
        out["states"] = states
        return out


def make_wiping(
    table: Table,
    n_trajectories: int = 10,
    n_steps: int = 150,
    *,
    arm: WipingArm | None = None,
    max_offset: float = 0.02,
    max_axis_tilt: float = 6.0,
    start_offset: float = 0.03,
    start_tilt: float = 8.0,
    random_state: None | int | np.random.Generator = None,
) -> ConstrainedDataset:
    """Wiping demonstrations on one table.

    Each trajectory starts at a random angle round the circle, its radius ~ U[0.7ρ, 1.3ρ],
    up to ``start_offset`` m off the table and its tool axis up to ``start_tilt`` degrees
    off −n; its task holds the tip at an offset δ ~ U[−max_offset, max_offset] m from the
    table and the axis at a* within ``max_axis_tilt`` degrees of −n.

    Parameters
    ----------
    table : Table
    n_trajectories, n_steps : int, default=10, 150
        Trajectories and steps of dt = :data:`WIPING_DT` each (one sample per step).
    arm : WipingArm, optional
    max_offset, max_axis_tilt, start_offset, start_tilt : float
        As above (metres and degrees).
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    ConstrainedDataset
        Trajectory by trajectory in time order; ``info`` holds ``table``, ``start_states``
        (n_trajectories, 7), ``offsets`` (n_trajectories,), ``axis_targets``
        (n_trajectories, 3), ``dt``, ``n_steps`` and ``states`` (n_trajectories,
        n_steps + 1, 7).
    """
    n_trajectories = check_positive_int(n_trajectories, "n_trajectories")
    n_steps = check_positive_int(n_steps, "n_steps")
    for name, value in (
        ("max_offset", max_offset),
        ("max_axis_tilt", max_axis_tilt),
        ("start_offset", start_offset),
        ("start_tilt", start_tilt),
    ):
        check_nonnegative_float(value, name)
    if not isinstance(table, Table):
        raise ValueError(f"table must be a Table; got {type(table).__name__}.")
    arm = WipingArm() if arm is None else arm
    rng = make_rng(random_state, stream="data")
    n, tangents = table.normal, table.tangents

    def tilted(max_degrees: float) -> NDArray[np.float64]:
        angles = np.deg2rad(rng.uniform(-max_degrees, max_degrees, (n_trajectories, 2)))
        return _normalise(-n + np.tan(angles) @ tangents)

    phase = rng.uniform(0.0, 2 * np.pi, n_trajectories)
    radius = CIRCLE_RADIUS * rng.uniform(0.7, 1.3, n_trajectories)
    in_plane = np.stack([np.cos(phase), np.sin(phase)], axis=1) @ tangents
    tips = table.point + radius[:, None] * in_plane
    tips += rng.uniform(-start_offset, start_offset, (n_trajectories, 1)) * n
    q0 = arm.place(tips, tilted(start_tilt))
    offsets = rng.uniform(-max_offset, max_offset, n_trajectories)
    axis_targets = tilted(max_axis_tilt)
    run = arm.rollout(q0, n_steps, table, offsets=offsets, axis_targets=axis_targets)
    n_samples = n_trajectories * n_steps

    def flat(key: str) -> NDArray[np.float64]:
        return run[key].reshape(n_samples, *run[key].shape[2:])

    info = {
        "system": "wiping",
        "table": table,
        "start_states": q0,
        "offsets": offsets,
        "axis_targets": axis_targets,
        "dt": WIPING_DT,
        "n_steps": n_steps,
        "states": run["states"],
        "per_sample": {"time_index": np.tile(np.arange(n_steps), n_trajectories)},
    }
    return ConstrainedDataset(
        X=run["states"][:, :-1].reshape(n_samples, 7),
        U=flat("U"),
        U_ts=flat("U_ts"),
        U_ns=flat("U_ns"),
        Pi=flat("Pi"),
        A=flat("A"),
        b=flat("b"),
        N=flat("N"),
        trajectory=np.repeat(np.arange(n_trajectories), n_steps),
        info=info,
    )
