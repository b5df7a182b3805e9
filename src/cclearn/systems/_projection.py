"""Exact decomposition of an action into task-space and null-space parts.

Notation (Lin & Howard, eq. 1-4)::

    A(x) u = b(x)                      constraint, A of shape (S, n_action)
    u = A⁺ b + N π,  N = I - A⁺ A      observed action
    u_ts = A⁺ b,     u_ns = N π        task-space / null-space components
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._linalg import null_space_projection

__all__ = ["constrained_action"]


def constrained_action(
    A: NDArray[np.float64], b: NDArray[np.float64], Pi: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Compose ``u = A⁺ b + N π`` for a batch of samples.

    Parameters
    ----------
    A : ndarray of shape (n_samples, n_constraints, n_action)
        Constraint matrices.
    b : ndarray of shape (n_samples, n_constraints)
        Task-space policy values.
    Pi : ndarray of shape (n_samples, n_action)
        Null-space policy values.

    Returns
    -------
    U : ndarray of shape (n_samples, n_action)
        Actions ``U_ts + U_ns``.
    U_ts : ndarray of shape (n_samples, n_action)
        Task-space components ``A⁺ b``.
    U_ns : ndarray of shape (n_samples, n_action)
        Null-space components ``N π``.
    N : ndarray of shape (n_samples, n_action, n_action)
        Projections ``I - A⁺ A``.
    """
    A_pinv = np.linalg.pinv(A)
    N = null_space_projection(A)
    U_ts = np.einsum("nas,ns->na", A_pinv, b)
    U_ns = np.einsum("nab,nb->na", N, Pi)
    return U_ts + U_ns, U_ts, U_ns, N
