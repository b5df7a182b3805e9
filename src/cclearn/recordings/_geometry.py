"""Geometry of a surface recording: the plane and the quadric through the positions, and
the angle between a direction and learnt constraint rows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_matrix

__all__ = ["QuadricSurface", "constraint_angle", "fit_quadric", "plane_normal"]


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


def _quadric_terms(a: NDArray, b: NDArray) -> NDArray:
    return np.column_stack([np.ones_like(a), a, b, a * a, a * b, b * b])


@dataclass(frozen=True)
class QuadricSurface:
    """A quadric height field over the principal plane of points (see :func:`fit_quadric`).

    In the frame of the total-least-squares plane (centre c, in-plane unit vectors e₁, e₂,
    normal n) the surface is h = k₀ + k₁a + k₂b + k₃a² + k₄ab + k₅b², with a, b the
    in-plane coordinates and h the height along n: a sphere cap, a cylinder or a saddle of
    modest extent is one, to second order.

    Attributes
    ----------
    centre : ndarray of shape (3,)
    frame : ndarray of shape (3, 3)
        Rows e₁, e₂, n.
    coefficients : ndarray of shape (6,)
        k₀ … k₅.
    rms : float
        Rms height residual of the points (metres for a recording in metres).
    """

    centre: NDArray[np.float64]
    frame: NDArray[np.float64]
    coefficients: NDArray[np.float64]
    rms: float

    def local(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Coordinates (a, b, h) of positions of shape (n, 3) in the principal frame."""
        P = check_matrix(positions, "positions")
        if P.shape[1] != 3:
            raise ValueError(f"positions must have 3 columns; got shape {P.shape}.")
        return (P - self.centre) @ self.frame.T

    def normals(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Unit normals of shape (n, 3) of the quadric below (or above) each position.

        Oriented like the plane's normal (positive along n).
        """
        a, b, _ = self.local(positions).T
        k = self.coefficients
        slope_a = k[1] + 2.0 * k[3] * a + k[4] * b
        slope_b = k[2] + k[4] * a + 2.0 * k[5] * b
        local = np.column_stack([-slope_a, -slope_b, np.ones_like(a)])
        local /= np.linalg.norm(local, axis=1, keepdims=True)
        return local @ self.frame

    def surface(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """Points of the quadric over in-plane coordinates a, b: shape ``a.shape + (3,)``."""
        a, b = np.broadcast_arrays(
            np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        )
        h = (_quadric_terms(a.ravel(), b.ravel()) @ self.coefficients).reshape(a.shape)
        local = np.stack([a, b, h], axis=-1)
        return self.centre + local @ self.frame


def fit_quadric(positions: ArrayLike) -> QuadricSurface:
    """Least-squares quadric height field over the principal plane of 3-D points.

    The smooth surface against which a state-dependent constraint learnt from a recording
    is checked: on a curved surface the normals of one plane are off by the curvature, the
    normals of a quadric only by what second order misses.

    Parameters
    ----------
    positions : array-like of shape (n, 3)
        At least 6 points that do not lie on a line.

    Returns
    -------
    QuadricSurface
    """
    P = check_matrix(positions, "positions", min_rows=6)
    if P.shape[1] != 3:
        raise ValueError(f"positions must have 3 columns; got shape {P.shape}.")
    normal, centre, _ = plane_normal(P)
    in_plane = np.linalg.svd(normal.reshape(1, 3))[2][1:]
    frame = np.vstack([in_plane, normal])
    if np.linalg.det(frame) < 0:
        frame[0] *= -1.0
    a, b, h = ((P - centre) @ frame.T).T
    terms = _quadric_terms(a, b)
    # scaled columns: the squares of coordinates in metres are tiny beside the constant
    scale = np.maximum(np.abs(terms).max(axis=0), np.finfo(float).tiny)
    solution, _, rank, _ = np.linalg.lstsq(terms / scale, h, rcond=None)
    if rank < terms.shape[1]:
        raise ValueError(
            "positions must spread over a patch of the surface to fit a quadric; they lie "
            "(nearly) on a line."
        )
    coefficients = solution / scale
    rms = float(np.sqrt(np.mean((h - terms @ coefficients) ** 2)))
    return QuadricSurface(centre=centre, frame=frame, coefficients=coefficients, rms=rms)
