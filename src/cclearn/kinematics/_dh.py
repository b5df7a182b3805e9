"""Denavit–Hartenberg rows as joint origins of a :class:`~cclearn.kinematics.SerialChain`.

Each row of a table is (a, α, d, θ_offset) of one revolute joint whose variable is
θ = q + θ_offset; lengths in metres, angles in radians.

Standard DH (Denavit and Hartenberg 1955): the link transform of row i is
    T_i = R_z(θ_i) T_z(d_i) T_x(a_i) R_x(α_i),
so joint i turns about the z axis of the frame left by row i − 1.

Modified DH (Craig, *Introduction to Robotics*, §3.4): row i holds (a_{i−1}, α_{i−1}, d_i,
θ_offset_i) and
    T_i = R_x(α_{i−1}) T_x(a_{i−1}) R_z(θ_i) T_z(d_i).

Either way the product of the rows is a chain of the form
    M_0 R_z(q_1) M_1 R_z(q_2) … R_z(q_n) M_n,
whose fixed factors are what :class:`~cclearn.kinematics.SerialChain` calls the joint
origins (M_0 … M_{n−1}, each ending with R_z(θ_offset)) and the flange (M_n); every axis
is z.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_choice, check_matrix
from ._frames import rotation_x, rotation_z, transform

__all__ = ["DH_CONVENTIONS", "dh_origins"]

#: The two conventions :func:`dh_origins` reads.
DH_CONVENTIONS = ("standard", "modified")


def dh_origins(
    table: ArrayLike, convention: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Joint origins, axes and flange transform of a DH table.

    Parameters
    ----------
    table : array-like of shape (n_joints, 4)
        Rows (a, α, d, θ_offset), see the module notes for what each means per convention.
    convention : {"standard", "modified"}

    Returns
    -------
    origins : ndarray of shape (n_joints, 4, 4)
    axes : ndarray of shape (n_joints, 3)
        All (0, 0, 1).
    flange : ndarray of shape (4, 4)
        The transform after the last joint.
    """
    convention = check_choice(convention, "convention", DH_CONVENTIONS)
    table = check_matrix(table, "table", n_columns=4)
    n_joints = table.shape[0]
    origins = np.empty((n_joints, 4, 4))
    # lead: the fixed factor left over from the previous row, to precede the next joint
    lead = np.eye(4)
    for i, (a, alpha, d, offset) in enumerate(table):
        offset_turn = transform(rotation_z(offset))
        if convention == "standard":
            origins[i] = lead @ offset_turn
            lead = transform(translation=[0.0, 0.0, d]) @ transform(
                rotation_x(alpha), [a, 0.0, 0.0]
            )
        else:
            twist = transform(rotation_x(alpha)) @ transform(translation=[a, 0.0, 0.0])
            origins[i] = lead @ twist @ offset_turn
            lead = transform(translation=[0.0, 0.0, d])
    axes = np.tile([0.0, 0.0, 1.0], (n_joints, 1))
    return origins, axes, lead
