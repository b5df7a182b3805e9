"""Unit vectors in hyperspherical coordinates (paper eq. (11) ``alpha-representation``).

A unit vector â ∈ R^d is written with d − 1 angles θ = (θ_1, …, θ_{d−1}):

    â_1 = cos θ_1
    â_k = sin θ_1 ⋯ sin θ_{k−1} cos θ_k        (1 < k < d)
    â_d = sin θ_1 ⋯ sin θ_{d−1}

so that every θ gives a unit vector and the optimiser needs no constraint.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["unit_vector", "unit_vector_jacobian", "angles_from_vector"]


def unit_vector(theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Map angles to unit vectors.

    Parameters
    ----------
    theta : ndarray of shape (n_samples, d - 1)

    Returns
    -------
    ndarray of shape (n_samples, d)
        Unit vectors â(θ), one per row.
    """
    theta = np.asarray(theta, dtype=np.float64)
    n, n_angles = theta.shape
    sin, cos = np.sin(theta), np.cos(theta)
    # prefix[:, k] = sin θ_1 ⋯ sin θ_k (prefix[:, 0] = 1)
    prefix = np.ones((n, n_angles + 1))
    prefix[:, 1:] = np.cumprod(sin, axis=1)
    out = prefix.copy()
    out[:, :n_angles] *= cos
    return out


def unit_vector_jacobian(theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Derivative of :func:`unit_vector` with respect to the angles.

    Parameters
    ----------
    theta : ndarray of shape (n_samples, d - 1)

    Returns
    -------
    ndarray of shape (n_samples, d, d - 1)
        ``out[n, k, j] = ∂â_k / ∂θ_j`` at ``theta[n]``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    n, n_angles = theta.shape
    d = n_angles + 1
    sin, cos = np.sin(theta), np.cos(theta)
    prefix = np.ones((n, d))
    prefix[:, 1:] = np.cumprod(sin, axis=1)
    # the last component carries no cosine factor
    tail = np.ones((n, d))
    tail[:, :n_angles] = cos
    jac = np.zeros((n, d, n_angles))
    for j in range(n_angles):  # loop over angles (d - 1 of them), never over samples
        # ∂(prefix_k)/∂θ_j: sin θ_j replaced by cos θ_j in the product, for k > j
        swapped = sin.copy()
        swapped[:, j] = cos[:, j]
        d_prefix = np.zeros((n, d))
        d_prefix[:, j + 1 :] = np.cumprod(swapped, axis=1)[:, j:]
        jac[:, :, j] = d_prefix * tail
        # ∂(cos θ_j)/∂θ_j in component j itself
        jac[:, j, j] = -prefix[:, j] * sin[:, j]
    return jac


def angles_from_vector(vector: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of :func:`unit_vector`: angles of the direction of each row.

    Parameters
    ----------
    vector : ndarray of shape (n_samples, d)
        Non-zero vectors (they need not be unit length).

    Returns
    -------
    ndarray of shape (n_samples, d - 1)
        Angles θ with ``unit_vector(θ)`` equal to the normalised rows.
    """
    vector = np.asarray(vector, dtype=np.float64)
    d = vector.shape[1]
    # norm of the trailing part a_k, …, a_d for each k
    tail_norm = np.sqrt(np.cumsum(vector[:, ::-1] ** 2, axis=1)[:, ::-1])
    theta = np.empty((vector.shape[0], d - 1))
    for k in range(d - 2):
        theta[:, k] = np.arctan2(tail_norm[:, k + 1], vector[:, k])
    theta[:, d - 2] = np.arctan2(vector[:, d - 1], vector[:, d - 2])
    return theta
