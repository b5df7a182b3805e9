"""Rigid transforms used to describe a chain: 4×4 homogeneous matrices, URDF's
roll-pitch-yaw angles, elementary rotations and the skew matrix of a vector.

A homogeneous transform ``T = [[R, p], [0, 1]]`` maps coordinates in a child frame to its
parent frame (R a rotation, p the child origin in parent coordinates).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "check_transform",
    "rotation_x",
    "rotation_z",
    "rpy_transform",
    "skew",
    "transform",
]


def skew(vector: ArrayLike) -> NDArray[np.float64]:
    """The matrix [v]× with [v]× w = v × w.

    Parameters
    ----------
    vector : array-like of shape (3,)

    Returns
    -------
    ndarray of shape (3, 3)
    """
    x, y, z = np.asarray(vector, dtype=np.float64)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def transform(
    rotation: ArrayLike | None = None, translation: ArrayLike | None = None
) -> NDArray[np.float64]:
    """A 4×4 homogeneous transform from a rotation (default I) and a translation (default 0)."""
    out = np.eye(4)
    if rotation is not None:
        out[:3, :3] = rotation
    if translation is not None:
        out[:3, 3] = translation
    return out


def rotation_x(angle: float) -> NDArray[np.float64]:
    """Rotation by ``angle`` (radians) about x, shape (3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation_z(angle: float) -> NDArray[np.float64]:
    """Rotation by ``angle`` (radians) about z, shape (3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotation_y(angle: float) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rpy_transform(xyz: ArrayLike, rpy: ArrayLike) -> NDArray[np.float64]:
    """The transform of a URDF ``<origin xyz=... rpy=...>``.

    URDF's roll, pitch and yaw are rotations about the fixed parent axes x, y, z in that
    order, so R = R_z(yaw) R_y(pitch) R_x(roll).

    Parameters
    ----------
    xyz : array-like of shape (3,)
    rpy : array-like of shape (3,)
        Roll, pitch, yaw in radians.

    Returns
    -------
    ndarray of shape (4, 4)
    """
    roll, pitch, yaw = np.asarray(rpy, dtype=np.float64)
    rotation = rotation_z(yaw) @ _rotation_y(pitch) @ rotation_x(roll)
    return transform(rotation, np.asarray(xyz, dtype=np.float64))


def check_transform(value: ArrayLike, name: str, *, atol: float = 1e-9) -> NDArray[np.float64]:
    """Return a float64 copy of a rigid transform, checked.

    Parameters
    ----------
    value : array-like of shape (4, 4) or (n, 4, 4)
    name : str
        Quoted in error messages.
    atol : float, default=1e-9
        Tolerance on RᵀR = I, det R = 1 and the last row (0, 0, 0, 1).

    Raises
    ------
    ValueError
        If the shape is wrong, an entry is not finite, or a matrix is not a rigid transform.
    """
    out = np.array(value, dtype=np.float64, copy=True)
    if out.shape[-2:] != (4, 4) or out.ndim not in (2, 3):
        raise ValueError(f"{name} must have shape (4, 4) or (n, 4, 4); got shape {out.shape}.")
    if not np.isfinite(out).all():
        raise ValueError(f"{name} contains NaN or infinity.")
    rotation = out[..., :3, :3]
    gram = np.swapaxes(rotation, -1, -2) @ rotation
    bottom = np.broadcast_to([0.0, 0.0, 0.0, 1.0], out[..., 3, :].shape)
    if (
        not np.allclose(gram, np.eye(3), rtol=0, atol=atol)
        or not np.allclose(np.linalg.det(rotation), 1.0, rtol=0, atol=atol)
        or not np.allclose(out[..., 3, :], bottom, rtol=0, atol=atol)
    ):
        raise ValueError(
            f"{name} must be rigid transforms [[R, p], [0, 0, 0, 1]] with R a rotation "
            f"(RᵀR = I, det R = 1, to {atol:g})."
        )
    return out
