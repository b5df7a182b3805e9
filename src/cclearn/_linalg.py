"""Linear algebra shared by the steps: the one place where a null-space projection
N = I − A⁺A is formed, and the orthonormal span of a feature matrix.

Notation (paper → code)
-----------------------
A(x)    ``A``     constraint matrix, shape (..., S, Q)
N(x)    return    null-space projection I − A⁺A, shape (..., Q, Q)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["column_space", "null_space_projection"]


def null_space_projection(
    A: NDArray[np.float64], *, orthonormal_rows: bool = False
) -> NDArray[np.float64]:
    """N = I − A⁺A (paper eq. (3)) for one matrix or a stack of them.

    Parameters
    ----------
    A : ndarray of shape (..., S, Q)
        Constraint matrices (S may be 0: then N = I).
    orthonormal_rows : bool, default=False
        The rows of each A are known to be orthonormal, so A⁺A = AᵀA and no
        pseudo-inverse is needed (the learnt constraints of step 2).

    Returns
    -------
    ndarray of shape (..., Q, Q)
        Symmetric projections. With ``orthonormal_rows`` I − AᵀA is symmetric as computed;
        otherwise I − A⁺A is symmetrised, ½ (N + Nᵀ), which removes the rounding
        asymmetry of the pseudo-inverse.
    """
    A = np.asarray(A, dtype=np.float64)
    eye = np.eye(A.shape[-1])
    if orthonormal_rows:
        return eye - np.einsum("...sq,...sr->...qr", A, A)
    N = eye - np.linalg.pinv(A) @ A
    return 0.5 * (N + np.swapaxes(N, -1, -2))


#: Singular values at or below this share of the largest are taken for zero by
#: :func:`column_space`.
COLUMN_RCOND = 1e-10


def column_space(features: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal columns spanning the columns of ``features``.

    The left singular vectors whose singular values exceed :data:`COLUMN_RCOND` times
    the largest (none for a zero or empty matrix).

    Parameters
    ----------
    features : ndarray of shape (n_samples, n_features)

    Returns
    -------
    ndarray of shape (n_samples, k)
        k ≤ min(n_samples, n_features) columns, orthonormal.
    """
    left, values, _ = np.linalg.svd(features, full_matrices=False)
    if not values.size or not values[0] > 0:
        return left[:, :0]
    return left[:, values > COLUMN_RCOND * values[0]]
