"""Geometry of a surface recording: the plane through the positions, and the angle
between a direction and learnt constraint rows."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_matrix

__all__ = ["constraint_angle", "plane_normal"]


def plane_normal(positions: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Total-least-squares plane through points: its unit normal, centre and rms distance.

    Parameters
    ----------
    positions : array-like of shape (n, 3) (or (n, d): a hyperplane)

    Returns
    -------
    normal : ndarray of shape (d,)
        The right singular vector of the centred points with the smallest singular value,
        signed so that its largest component is positive.
    centre : ndarray of shape (d,)
    rms : float
        Root-mean-square distance of the points from the plane.
    """
    P = check_matrix(positions, "positions", min_rows=3)
    if P.shape[1] < 2:
        raise ValueError(f"positions must have at least 2 columns; got shape {P.shape}.")
    centre = P.mean(axis=0)
    _, singular, Vt = np.linalg.svd(P - centre, full_matrices=False)
    normal = Vt[-1]
    normal = normal * np.sign(normal[np.argmax(np.abs(normal))])
    rms = float(singular[-1] / np.sqrt(P.shape[0])) if singular.size == P.shape[1] else 0.0
    return normal, centre, rms


def constraint_angle(rows: ArrayLike, normal: ArrayLike) -> float:
    """Angle in degrees between a direction and the span of constraint rows.

    Parameters
    ----------
    rows : array-like of shape (S, d)
        Constraint vectors (any basis of the constraint's row space).
    normal : array-like of shape (d,)

    Returns
    -------
    float
        In [0, 90]; NaN when S = 0 (no constraint was learnt).
    """
    normal = check_matrix(np.asarray(normal, dtype=np.float64).reshape(1, -1), "normal")[0]
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != normal.size:
        raise ValueError(f"rows must have shape (S, {normal.size}); got {rows.shape}.")
    if rows.shape[0] == 0:
        return float("nan")
    basis = np.linalg.svd(rows, full_matrices=False)[2]
    unit = normal / np.linalg.norm(normal)
    inside = float(np.linalg.norm(basis @ unit))
    outside = float(np.linalg.norm(unit - basis.T @ (basis @ unit)))
    return float(np.degrees(np.arctan2(outside, inside)))
