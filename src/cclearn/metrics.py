"""Evaluation criteria of the paper (§4.1) and a subspace distance.

All three errors are normalised by N σ²_u, with σ²_u the total variance of the observed
actions U (the trace of their covariance), so that 1 means "as large as the data's spread".

* NPPE, eq. (12) ``NPPE``:  (1 / N σ²_u) Σ_n ‖N_n π_n − Ñ_n π_n‖²
* NPOE, eq. (13) ``NPOE``:  (1 / N σ²_u) Σ_n ‖u_ns,n − Ñ_n u_ns,n‖² + ‖Ñ_n u_ts,n‖²
* NNCE, eq. (14) ``NNCE``:  (1 / N σ²_u) Σ_n ‖u_ns,n − ũ_ns,n‖²

Errors of a learnt null-space policy π̃ (Howard et al. 2009) are normalised the same way
but by σ²_π, the total variance of the true policy samples π_n, since they compare policies
rather than actions:

* NUPE:  (1 / N σ²_π) Σ_n ‖π_n − π̃_n‖²            (the unconstrained policy)
* NCPE:  (1 / N σ²_π) Σ_n ‖N_n π_n − N_n π̃_n‖²    (the policy under the true constraint)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import check_matrix, check_same_rows, check_stack

__all__ = ["total_variance", "nppe", "npoe", "nnce", "nupe", "ncpe", "subspace_distance"]


def total_variance(U: ArrayLike) -> float:
    """σ²_u: the trace of the covariance of the observed actions.

    Parameters
    ----------
    U : array-like of shape (n_samples, n_action)

    Returns
    -------
    float
    """
    U = check_matrix(U, "U", min_rows=2)
    variance = float(np.sum(np.var(U, axis=0, ddof=1)))
    if variance == 0:
        raise ValueError("U has zero variance, so the normalised errors are undefined.")
    return variance


def _projections(N: ArrayLike, name: str, n_samples: int, n_action: int) -> NDArray[np.float64]:
    return check_stack(N, name, (n_samples, n_action, n_action))


def nppe(N_true: ArrayLike, N_pred: ArrayLike, Pi: ArrayLike, U: ArrayLike) -> float:
    """Normalised projected policy error, paper eq. (12) ``NPPE``.

    Parameters
    ----------
    N_true, N_pred : array-like of shape (n_samples, n_action, n_action)
        True and learnt projections.
    Pi : array-like of shape (n_samples, n_action)
        Samples π(x_n) of the null-space policy.
    U : array-like of shape (n_samples_u, n_action)
        Observed actions whose total variance normalises the error.

    Returns
    -------
    float
    """
    Pi = check_matrix(Pi, "Pi")
    n, q = Pi.shape
    N_true = _projections(N_true, "N_true", n, q)
    N_pred = _projections(N_pred, "N_pred", n, q)
    difference = np.einsum("nij,nj->ni", N_true - N_pred, Pi)
    return float(np.sum(difference**2) / (n * total_variance(_columns(U, q))))


def npoe(N_pred: ArrayLike, U_ns: ArrayLike, U_ts: ArrayLike, U: ArrayLike) -> float:
    """Normalised projected observation error, paper eq. (13) ``NPOE``.

    Parameters
    ----------
    N_pred : array-like of shape (n_samples, n_action, n_action)
    U_ns, U_ts : array-like of shape (n_samples, n_action)
        True null-space and task-space components.
    U : array-like of shape (n_samples_u, n_action)

    Returns
    -------
    float
    """
    U_ns = check_matrix(U_ns, "U_ns")
    U_ts = check_matrix(U_ts, "U_ts", n_columns=U_ns.shape[1])
    n = check_same_rows(U_ns=U_ns, U_ts=U_ts)
    q = U_ns.shape[1]
    N_pred = _projections(N_pred, "N_pred", n, q)
    kept = U_ns - np.einsum("nij,nj->ni", N_pred, U_ns)
    leaked = np.einsum("nij,nj->ni", N_pred, U_ts)
    return float((np.sum(kept**2) + np.sum(leaked**2)) / (n * total_variance(_columns(U, q))))


def nnce(U_ns: ArrayLike, U_ns_pred: ArrayLike, U: ArrayLike) -> float:
    """Normalised null-space component error, paper eq. (14) ``NNCE``.

    Parameters
    ----------
    U_ns, U_ns_pred : array-like of shape (n_samples, n_action)
        True and learnt null-space components.
    U : array-like of shape (n_samples_u, n_action)

    Returns
    -------
    float
    """
    U_ns = check_matrix(U_ns, "U_ns")
    U_ns_pred = check_matrix(U_ns_pred, "U_ns_pred", n_columns=U_ns.shape[1])
    n = check_same_rows(U_ns=U_ns, U_ns_pred=U_ns_pred)
    error = np.sum((U_ns - U_ns_pred) ** 2)
    return float(error / (n * total_variance(_columns(U, U_ns.shape[1]))))


def _policies(Pi_true: ArrayLike, Pi_pred: ArrayLike) -> tuple[NDArray, NDArray, int]:
    Pi_true = check_matrix(Pi_true, "Pi_true", min_rows=2)
    Pi_pred = check_matrix(Pi_pred, "Pi_pred", n_columns=Pi_true.shape[1])
    return Pi_true, Pi_pred, check_same_rows(Pi_true=Pi_true, Pi_pred=Pi_pred)


def nupe(Pi_true: ArrayLike, Pi_pred: ArrayLike) -> float:
    """Normalised unconstrained policy error (1 / N σ²_π) Σ_n ‖π_n − π̃_n‖².

    σ²_π is :func:`total_variance` of ``Pi_true``. Only the part of π inside the observed
    null spaces can be learnt (see :mod:`cclearn._policy`), so NUPE can stay large under
    one constant constraint while :func:`ncpe` is small.

    Parameters
    ----------
    Pi_true, Pi_pred : array-like of shape (n_samples, n_action)
        True policy samples π(x_n) and predictions π̃(x_n); at least two samples.

    Returns
    -------
    float
    """
    Pi_true, Pi_pred, n = _policies(Pi_true, Pi_pred)
    return float(np.sum((Pi_true - Pi_pred) ** 2) / (n * total_variance(Pi_true)))


def ncpe(N_true: ArrayLike, Pi_true: ArrayLike, Pi_pred: ArrayLike) -> float:
    """Normalised constrained policy error (1 / N σ²_π) Σ_n ‖N_n π_n − N_n π̃_n‖².

    σ²_π is :func:`total_variance` of ``Pi_true``. Pass the projections of the constraint
    of interest: the training constraint measures the fit, a new one the transfer.

    Parameters
    ----------
    N_true : array-like of shape (n_samples, n_action, n_action)
        True null-space projections N(x_n).
    Pi_true, Pi_pred : array-like of shape (n_samples, n_action)
        True policy samples and predictions; at least two samples.

    Returns
    -------
    float
    """
    Pi_true, Pi_pred, n = _policies(Pi_true, Pi_pred)
    N_true = _projections(N_true, "N_true", n, Pi_true.shape[1])
    difference = np.einsum("nij,nj->ni", N_true, Pi_true - Pi_pred)
    return float(np.sum(difference**2) / (n * total_variance(Pi_true)))


def subspace_distance(A_true: ArrayLike, A_pred: ArrayLike) -> NDArray[np.float64]:
    """Largest principal angle between the row spaces of true and learnt constraints.

    Ã is defined only up to its row space (any invertible mix of its rows, signs
    included, gives the same Ñ), so rows are compared as subspaces.

    Parameters
    ----------
    A_true : array-like of shape (n_samples, S_true, n_action)
    A_pred : array-like of shape (n_samples, S_pred, n_action)

    Returns
    -------
    ndarray of shape (n_samples,)
        Angles in radians in [0, π/2]; π/2 when the ranks differ (one subspace then has a
        direction orthogonal to the other).
    """
    A_true = check_stack(A_true, "A_true", (None, None, None))
    A_pred = check_stack(A_pred, "A_pred", (A_true.shape[0], None, A_true.shape[2]))
    if A_true.shape[1] != A_pred.shape[1]:
        return np.full(A_true.shape[0], np.pi / 2)
    if A_true.shape[1] == 0:
        return np.zeros(A_true.shape[0])
    basis_true = _row_basis(A_true)
    basis_pred = _row_basis(A_pred)
    # sin of the largest angle is the norm of the part of one basis outside the other;
    # unlike arccos of the cosines it keeps full precision for small angles
    outside = basis_pred - np.einsum("nqi,nri,nrj->nqj", basis_true, basis_true, basis_pred)
    sines = np.linalg.svd(outside, compute_uv=False).max(axis=1)
    return np.arcsin(np.clip(sines, 0.0, 1.0))


def _row_basis(A: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal basis (n, n_action, S) of the row space of each A_n."""
    q, _ = np.linalg.qr(np.swapaxes(A, 1, 2))
    return q


def _columns(U: ArrayLike, n_action: int) -> NDArray[np.float64]:
    return check_matrix(U, "U", n_columns=n_action, min_rows=2)
