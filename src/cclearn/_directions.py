"""Constraint vectors as functions of angles, with their derivatives.

Vector s of Algorithm 1 must be a unit vector orthogonal to the s − 1 vectors before it.
It is written in an orthonormal basis B_n (Q × k) of the k = Q − s + 1 directions still
free at x_n,

    α_n = B_n â(θ_n),      θ_n = Θ f_n,

with â the unit vector of eq. (11) ``alpha-representation`` in k dimensions and the angles
linear in a feature vector f_n (a one for constant vectors, β(x_n) for state-dependent
ones). For a selection-matrix row the same construction runs in task space (the free
directions left by earlier rows of Λ), and the action-space vector is the new row of
Λ J_n made orthogonal to the earlier ones (:func:`orthogonalise`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._hypersphere import unit_vector, unit_vector_jacobian

__all__ = [
    "Direction",
    "orthogonalise",
    "chart_towards",
    "complement_basis",
    "framed_direction",
    "orthonormal_rows",
    "orthonormal_stack",
    "selection_rows",
]

_TINY = 1e-300


@dataclass
class Direction:
    """Constraint vectors α (n, Q) and their derivative dα/dθ_n (n, Q, D)."""

    alpha: NDArray[np.float64]
    d_alpha: NDArray[np.float64] | None


def orthogonalise(
    raw: NDArray[np.float64],
    d_raw: NDArray[np.float64] | None,
    previous: NDArray[np.float64],
) -> Direction:
    """Normalise ``N_prev v`` and carry the derivative through.

    Parameters
    ----------
    raw : ndarray of shape (n, Q)
        Raw directions v_n.
    d_raw : ndarray of shape (n, Q, D) or None
        dv_n/dθ_n; ``None`` skips the derivative.
    previous : ndarray of shape (n, S_prev, Q)
        Orthonormal constraint vectors fitted before, per sample.
    """
    along = np.einsum("nsq,nq->ns", previous, raw)
    z = raw - np.einsum("nsq,ns->nq", previous, along)
    norm = np.maximum(np.linalg.norm(z, axis=1), _TINY)
    alpha = z / norm[:, None]
    if d_raw is None:
        return Direction(alpha, None)
    # d(N_prev v) = N_prev dv ;  dα = (I − α αᵀ) dz / ‖z‖
    dz = d_raw - np.einsum("nsq,nsd->nqd", previous, np.einsum("nsq,nqd->nsd", previous, d_raw))
    d_alpha = (dz - alpha[:, :, None] * np.einsum("nq,nqd->nd", alpha, dz)[:, None, :]) / norm[
        :, None, None
    ]
    return Direction(alpha, d_alpha)


def selection_rows(
    selection: NDArray[np.float64], jacobians: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Orthonormal rows of Λ J(x_n): the rows of Λ J_n orthogonalised in turn.

    Parameters
    ----------
    selection : ndarray of shape (S, n_task)
        Λ.
    jacobians : ndarray of shape (n_samples, n_task, n_action)

    Returns
    -------
    ndarray of shape (n_samples, S, n_action)
    """
    raw = np.einsum("ntq,st->nsq", jacobians, selection)
    rows = np.zeros((raw.shape[0], 0, raw.shape[2]))
    for s in range(raw.shape[1]):  # S rows, each vectorised over samples
        alpha = orthogonalise(raw[:, s], None, rows).alpha
        rows = np.concatenate([rows, alpha[:, None, :]], axis=1)
    return rows


def chart_towards(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """Householder reflection R with R e_d = direction / ‖direction‖.

    The hyperspherical angles are singular where some sin θ_j = 0. Writing a vector as
    R â(θ) and starting from θ = (π/2, …, π/2), where â = e_d, puts the start in the
    middle of a regular chart, a quarter turn away from every singularity.

    Parameters
    ----------
    direction : ndarray of shape (d,)

    Returns
    -------
    ndarray of shape (d, d)
        Symmetric and orthogonal.
    """
    d = direction.size
    target = direction / np.linalg.norm(direction)
    w = -target
    w[-1] += 1.0  # w = e_d − target
    norm_sq = float(w @ w)
    if norm_sq < 1e-24:
        return np.eye(d)
    return np.eye(d) - 2.0 * np.outer(w, w) / norm_sq


def complement_basis(
    previous: NDArray[np.float64], frame: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Orthonormal basis of the directions left free by ``previous``, near ``frame``.

    B = M (MᵀM)^(−1/2) with M = N_prev F: the symmetric (Löwdin) orthonormalisation,
    which is smooth in x and treats the columns of F alike, so that B(F R) = B(F) R for
    any rotation R.

    Parameters
    ----------
    previous : ndarray of shape (n, S_prev, Q)
        Orthonormal rows fitted before.
    frame : ndarray of shape (Q, k)
        Orthonormal columns, k = Q − S_prev.

    Returns
    -------
    ndarray of shape (n, Q, k)
    """
    projected = frame[None] - np.einsum(
        "nsq,nsk->nqk", previous, np.einsum("nsq,qk->nsk", previous, frame)
    )
    gram = np.einsum("nqi,nqj->nij", projected, projected)
    values, vectors = np.linalg.eigh(gram)
    values = np.maximum(values, _TINY)
    inverse_root = np.einsum("nik,nk,njk->nij", vectors, 1.0 / np.sqrt(values), vectors)
    return np.einsum("nqi,nij->nqj", projected, inverse_root)


def framed_direction(
    theta: NDArray[np.float64], basis: NDArray[np.float64], *, derivative: bool = True
) -> Direction:
    """Constraint vector α_n = B_n â(θ_n) in the free directions, and dα/dθ_n.

    Parameters
    ----------
    theta : ndarray of shape (n, k - 1)
    basis : ndarray of shape (n, Q, k)
        From :func:`complement_basis`.
    """
    alpha = np.einsum("nqk,nk->nq", basis, unit_vector(theta))
    if not derivative:
        return Direction(alpha, None)
    return Direction(alpha, np.einsum("nqk,nkd->nqd", basis, unit_vector_jacobian(theta)))


def orthonormal_rows(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """Gram–Schmidt of the rows (S, m) in order: row s spans the first s + 1 given rows.

    Signs follow the given rows (positive diagonal of the triangular factor).
    """
    if rows.shape[0] == 0:
        return rows.copy()
    q, r = np.linalg.qr(rows.T)
    return (q * np.sign(np.where(np.diag(r) == 0, 1.0, np.diag(r)))).T


def orthonormal_stack(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per-sample Gram–Schmidt of stacked rows (n, S, m), nested as in
    :func:`orthonormal_rows` (signs as NumPy's QR gives them)."""
    q, _ = np.linalg.qr(np.swapaxes(rows, 1, 2))
    return np.swapaxes(q, 1, 2)
