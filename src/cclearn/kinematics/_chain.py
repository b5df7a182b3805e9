"""Forward kinematics and the geometric Jacobian of a serial chain of revolute joints,
batched over configurations.

Notation and variable names::

    q ∈ R^n                     q            joint angles of one configuration
    O_i = [[R_i⁰, p_i⁰], [0, 1]] origins[i]   fixed transform, frame of joint i−1 → joint i
    a_i (unit, joint frame)     axes[i]      axis of joint i
    Rot(a, q) = exp(q [a]×)                  rotation about a (Rodrigues)
    T_i = T_{i−1} O_i Rot(a_i, q_i)          frame i in the base frame (T_0 = I)
    T_e = T_n F                 flange       end effector (F: fixed flange/tool transform)
    z_i = R(T_{i−1} O_i) a_i                 axis of joint i in the base frame
    p_i                                      origin of joint frame i in the base frame
    J = [[z_i × (p_e − p_i)], [z_i]]         geometric Jacobian, 6 × n, base frame

The rows of J are the linear velocity of the end-effector origin (v_x, v_y, v_z) then the
angular velocity (ω_x, ω_y, ω_z), both in base coordinates: ṗ_e = J[:3] q̇ and ω = J[3:] q̇
(the convention of roboticstoolbox's ``jacob0`` and pinocchio's ``LOCAL_WORLD_ALIGNED``).

How it is vectorised: Rodrigues' formula Rot(a, q) = I + sin q K + (1 − cos q) K², K = [a]×,
makes each joint one stacked product with a constant 3 × 11 matrix,
    R_{i−1} [R_i⁰ | R_i⁰K | R_i⁰K² | p_i⁰ | R_i⁰ a_i],
from which R_i, p_i and z_i follow by scaling and adding (a loop over joints, none over
configurations, which are taken in blocks of a few thousand to keep the work in cache).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_matrix, check_matrix_rows, check_positive_int, make_rng
from ._dh import dh_origins
from ._frames import check_transform, skew
from ._urdf import read_urdf_chain

__all__ = ["OPERATIONAL_ROWS", "JacobianFunction", "SerialChain"]

#: Names of the six rows of the geometric Jacobian, in order.
OPERATIONAL_ROWS = ("v_x", "v_y", "v_z", "omega_x", "omega_y", "omega_z")

# Configurations per block: each block is one set of stacked products; blocks keep the
# temporaries in cache (100,000 Panda Jacobians took 0.13 s in blocks of 1024-4096 against
# 0.26 s in one block, measured on the project's 2-core machine).
_BLOCK = 2048


def _read_only(array: NDArray) -> NDArray:
    array.flags.writeable = False
    return array


def _blocks(n_samples: int):
    """Slices of at most :data:`_BLOCK` configurations covering 0 … n_samples."""
    for start in range(0, n_samples, _BLOCK):
        yield slice(start, min(start + _BLOCK, n_samples))


def _check_rows(rows: Sequence[int] | None) -> NDArray[np.intp] | None:
    """Distinct row indices into the six operational rows (None: all six)."""
    if rows is None:
        return None
    values = np.asarray(rows)
    if values.dtype == bool:
        if values.shape != (6,):
            raise ValueError(f"a boolean rows mask must have shape (6,); got {values.shape}.")
        values = np.flatnonzero(values)
    if (
        values.ndim != 1
        or values.size == 0
        or not np.issubdtype(values.dtype, np.integer)
        or values.min() < 0
        or values.max() > 5
        or np.unique(values).size != values.size
    ):
        raise ValueError(
            "rows must be distinct integers in 0..5 (0-2: linear velocity x, y, z; 3-5: "
            f"angular velocity x, y, z), or a boolean mask of length 6; got {rows!r}."
        )
    return _read_only(values.astype(np.intp))


class SerialChain:
    """A serial arm of revolute joints: forward kinematics and geometric Jacobian.

    Each joint i is a fixed transform ``origins[i]`` from the previous joint frame (the
    base frame for i = 0) followed by a rotation by q_i about ``axes[i]`` (as a URDF
    joint); ``flange`` is the fixed transform from the last joint frame to the end
    effector. See the module notes for the maths and the row order of the Jacobian.

    Parameters
    ----------
    origins : array-like of shape (n_joints, 4, 4)
        Rigid transforms O_i.
    axes : array-like of shape (n_joints, 3)
        Joint axes in the joint frames; normalised here.
    lower, upper : array-like of shape (n_joints,), optional
        Joint limits in radians (default ∓inf); ``lower <= upper``.
    flange : array-like of shape (4, 4), optional
        End-effector transform after the last joint (default I).
    joint_names : sequence of str, optional
        Default ``("joint_1", …)``.
    name : str, default="serial chain"

    Attributes
    ----------
    n_joints : int
    origins, axes, lower, upper, flange
        Read-only float64 arrays as above.
    joint_names : tuple of str
    """

    def __init__(
        self,
        origins: ArrayLike,
        axes: ArrayLike,
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        flange: ArrayLike | None = None,
        joint_names: Sequence[str] | None = None,
        name: str = "serial chain",
    ) -> None:
        origins = check_transform(origins, "origins")
        if origins.ndim != 3:
            raise ValueError(f"origins must have shape (n_joints, 4, 4); got {origins.shape}.")
        n_joints = origins.shape[0]
        if n_joints < 1:
            raise ValueError("a chain needs at least one joint; got origins of length 0.")
        axes = check_matrix(axes, "axes", n_columns=3)
        if axes.shape[0] != n_joints:
            raise ValueError(
                f"axes must have one row per joint ({n_joints}); got shape {axes.shape}."
            )
        norms = np.linalg.norm(axes, axis=1)
        if np.any(norms < 1e-12):
            raise ValueError(f"every axis must be non-zero; got norms {norms}.")
        self.origins = _read_only(origins)
        self.axes = _read_only(axes / norms[:, None])
        self.lower = _read_only(self._limit(lower, -np.inf, "lower", n_joints))
        self.upper = _read_only(self._limit(upper, np.inf, "upper", n_joints))
        if np.any(self.lower > self.upper):
            raise ValueError(f"lower must be <= upper; got {self.lower} and {self.upper}.")
        flange = np.eye(4) if flange is None else flange
        self.flange = _read_only(check_transform(flange, "flange"))
        if self.flange.shape != (4, 4):
            raise ValueError(f"flange must have shape (4, 4); got {self.flange.shape}.")
        if joint_names is None:
            joint_names = [f"joint_{i + 1}" for i in range(n_joints)]
        self.joint_names = tuple(str(joint) for joint in joint_names)
        if len(self.joint_names) != n_joints:
            raise ValueError(
                f"joint_names must name {n_joints} joints; got {len(self.joint_names)}."
            )
        self.name = str(name)
        self.n_joints = n_joints
        self._factors = self._joint_factors()

    @staticmethod
    def _limit(value, default, name, n_joints) -> NDArray[np.float64]:
        if value is None:
            return np.full(n_joints, default)
        out = np.array(value, dtype=np.float64)
        if out.shape != (n_joints,) or np.isnan(out).any():
            raise ValueError(
                f"{name} must be {n_joints} numbers (inf allowed, NaN not); got {value!r}."
            )
        return out

    def _joint_factors(self) -> NDArray[np.float64]:
        """Per joint the constant 3 × 11 matrix [R⁰ | R⁰K | R⁰K² | p⁰ | R⁰a] (module notes)."""
        factors = np.empty((self.n_joints, 3, 11))
        for i, (origin, axis) in enumerate(zip(self.origins, self.axes, strict=True)):
            rotation, K = origin[:3, :3], skew(axis)
            factors[i, :, 0:3] = rotation
            factors[i, :, 3:6] = rotation @ K
            factors[i, :, 6:9] = rotation @ K @ K
            factors[i, :, 9] = origin[:3, 3]
            factors[i, :, 10] = rotation @ axis
        return _read_only(factors)

    def __repr__(self) -> str:
        return f"SerialChain(name={self.name!r}, n_joints={self.n_joints})"

    # -- constructors ---------------------------------------------------------------------

    @classmethod
    def from_dh(
        cls,
        table: ArrayLike,
        *,
        convention: str = "modified",
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        tool: ArrayLike | None = None,
        joint_names: Sequence[str] | None = None,
        name: str = "serial chain",
    ) -> SerialChain:
        """A chain from Denavit–Hartenberg rows (see :mod:`cclearn.kinematics._dh`).

        Parameters
        ----------
        table : array-like of shape (n_joints, 4)
            Rows (a, α, d, θ_offset) in metres and radians.
        convention : {"modified", "standard"}, default="modified"
            Craig's modified DH, or the standard (distal) convention.
        lower, upper : array-like of shape (n_joints,), optional
        tool : array-like of shape (4, 4), optional
            A transform applied after the last DH row (e.g. a hand).
        joint_names : sequence of str, optional
        name : str, default="serial chain"
        """
        origins, axes, flange = dh_origins(table, convention)
        if tool is not None:
            flange = flange @ check_transform(tool, "tool")
        return cls(
            origins,
            axes,
            lower=lower,
            upper=upper,
            flange=flange,
            joint_names=joint_names,
            name=name,
        )

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        base_link: str,
        tip_link: str,
        *,
        tool: ArrayLike | None = None,
    ) -> SerialChain:
        """The chain from ``base_link`` to ``tip_link`` of a URDF file.

        Needs the optional dependency yourdfpy (``pip install 'cclearn[urdf]'``).
        Revolute and continuous joints become joints (continuous ones without limits),
        fixed joints are folded into the neighbouring transforms.

        Parameters
        ----------
        path : str or path-like
        base_link : str
            The link whose frame is the base frame of the chain.
        tip_link : str
            The link whose frame is the end effector.
        tool : array-like of shape (4, 4), optional
            A further transform after ``tip_link``.

        Raises
        ------
        ValueError
            For a missing file or link, a tip that does not descend from the base, or a
            prismatic, floating, planar or mimic joint on the way.
        """
        parts = read_urdf_chain(path, base_link, tip_link)
        flange = parts.flange if tool is None else parts.flange @ check_transform(tool, "tool")
        return cls(
            parts.origins,
            parts.axes,
            lower=parts.lower,
            upper=parts.upper,
            flange=flange,
            joint_names=parts.joint_names,
            name=parts.name,
        )

    # -- kinematics -----------------------------------------------------------------------

    def _frames(self, q: NDArray[np.float64]):
        """End-effector rotation (n, 3, 3) and position (n, 3); joint axes z_i and joint
        origins p_i in the base frame, each (n, n_joints, 3), for one block of q."""
        n = q.shape[0]
        sines, cosines = np.sin(q), 1.0 - np.cos(q)
        rotation = np.broadcast_to(np.eye(3), (n, 3, 3))
        position = np.zeros((n, 3))
        axes = np.empty((n, self.n_joints, 3))
        origins = np.empty((n, self.n_joints, 3))
        for i in range(self.n_joints):
            # one (3n × 3)(3 × 11) BLAS product: much faster than a stack of 3 × 3 ones
            product = (rotation.reshape(3 * n, 3) @ self._factors[i]).reshape(n, 3, 11)
            position = position + product[:, :, 9]
            origins[:, i] = position
            axes[:, i] = product[:, :, 10]
            rotation = product[:, :, 0:3] + sines[:, i, None, None] * product[:, :, 3:6]
            rotation += cosines[:, i, None, None] * product[:, :, 6:9]
        end_position = position + rotation @ self.flange[:3, 3]
        end_rotation = rotation @ self.flange[:3, :3]
        return end_rotation, end_position, axes, origins

    def _check_q(self, q: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        return check_matrix_rows(q, self.n_joints, "q")

    def forward_kinematics(self, q: ArrayLike) -> NDArray[np.float64]:
        """End-effector poses in the base frame.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles in radians (limits are not enforced; see :meth:`within_limits`).

        Returns
        -------
        poses : ndarray of shape (n_samples, 4, 4) or (4, 4)
            Homogeneous transforms T_e; a single configuration gives a single pose.
        """
        q, was_single = self._check_q(q)
        poses = np.zeros((q.shape[0], 4, 4))
        poses[:, 3, 3] = 1.0
        for block in _blocks(q.shape[0]):
            poses[block, :3, :3], poses[block, :3, 3], _, _ = self._frames(q[block])
        return poses[0] if was_single else poses

    def jacobian(self, q: ArrayLike, rows: Sequence[int] | None = None) -> NDArray[np.float64]:
        """Geometric Jacobian in the base frame.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles in radians.
        rows : sequence of int or boolean mask of length 6, optional
            Operational-space rows to keep, in the order given: 0, 1, 2 the linear velocity
            (x, y, z) of the end-effector origin, 3, 4, 5 the angular velocity (x, y, z);
            e.g. ``[0, 1, 2]`` for position only. Default: all six.

        Returns
        -------
        J : ndarray of shape (n_samples, n_rows, n_joints) or (n_rows, n_joints)
            ``n_rows`` = 6 or ``len(rows)``; a single configuration gives a single matrix.
        """
        selected = _check_rows(rows)
        q, was_single = self._check_q(q)
        J = np.empty((q.shape[0], 6, self.n_joints))
        for block in _blocks(q.shape[0]):
            _, position, axes, origins = self._frames(q[block])
            J[block, :3] = np.cross(axes, position[:, None, :] - origins).transpose(0, 2, 1)
            J[block, 3:] = axes.transpose(0, 2, 1)
        if selected is not None:
            J = J[:, selected]
        return J[0] if was_single else J

    def jacobian_function(self, rows: Sequence[int] | None = None) -> JacobianFunction:
        """A callable ``X -> J(X)`` for ``ConstraintModel(kind="selection", jacobian=...)``.

        Parameters
        ----------
        rows : sequence of int or boolean mask of length 6, optional
            As in :meth:`jacobian`.

        Returns
        -------
        JacobianFunction
            Maps states X of shape (n_samples, n_joints) (the joint angles) to Jacobians
            of shape (n_samples, n_rows, n_joints).
        """
        return JacobianFunction(self, rows)

    # -- joint limits ---------------------------------------------------------------------

    def within_limits(self, q: ArrayLike) -> NDArray[np.bool_]:
        """Whether each configuration lies within the joint limits (bounds included).

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)

        Returns
        -------
        ndarray of shape (n_samples,), bool
        """
        q, _ = self._check_q(q)
        return np.all((q >= self.lower) & (q <= self.upper), axis=1)

    def random_configurations(self, n_samples: int, random_state=None) -> NDArray[np.float64]:
        """Configurations drawn uniformly within the joint limits.

        Parameters
        ----------
        n_samples : int
        random_state : None, int or numpy.random.Generator, optional

        Returns
        -------
        q : ndarray of shape (n_samples, n_joints)

        Raises
        ------
        ValueError
            If a joint has an infinite limit.
        """
        n_samples = check_positive_int(n_samples, "n_samples")
        if not (np.isfinite(self.lower).all() and np.isfinite(self.upper).all()):
            raise ValueError(
                "random_configurations needs finite joint limits; this chain has "
                f"lower={self.lower}, upper={self.upper}."
            )
        rng = make_rng(random_state, stream="data")
        return rng.uniform(self.lower, self.upper, size=(n_samples, self.n_joints))


class JacobianFunction:
    """``X -> chain.jacobian(X, rows)``, the ``jacobian`` of a selection-kind constraint.

    Made by :meth:`SerialChain.jacobian_function`; picklable when the chain is. The states
    X must be the joint angles, shape (n_samples, n_joints).

    Parameters
    ----------
    chain : SerialChain
    rows : sequence of int or boolean mask of length 6, optional
        Operational-space rows (see :meth:`SerialChain.jacobian`).
    """

    def __init__(self, chain: SerialChain, rows: Sequence[int] | None = None) -> None:
        if not isinstance(chain, SerialChain):
            raise ValueError(f"chain must be a SerialChain; got {type(chain).__name__}.")
        self.chain = chain
        self.rows = _check_rows(rows)

    def __call__(self, X: ArrayLike) -> NDArray[np.float64]:
        """J(X) of shape (n_samples, n_rows, n_joints) for X of shape (n_samples, n_joints)."""
        X = check_matrix(X, "X", n_columns=self.chain.n_joints)
        return self.chain.jacobian(X, self.rows)

    def __repr__(self) -> str:
        rows = "all" if self.rows is None else [OPERATIONAL_ROWS[i] for i in self.rows]
        return f"JacobianFunction({self.chain!r}, rows={rows})"
