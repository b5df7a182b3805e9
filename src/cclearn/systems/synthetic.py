"""Synthetic constrained data of any size and rank, for tests and benchmarks.

Constraint rows are built exactly as :class:`cclearn.ConstraintModel` represents them:
α̂_s(x) = normalise(N_{s−1}(x) â(θ_s(x))) with hyperspherical angles θ_s(x) = θ_s + G_s x
(constant when ``state_dependent=False``), so a model with linear features can represent
the true constraint exactly.
"""

from __future__ import annotations

import numpy as np

from .._directions import orthogonalise
from .._hypersphere import unit_vector
from .._linalg import null_space_projection
from .._validation import make_rng
from ._dataset import ConstrainedDataset

__all__ = ["make_synthetic"]


def make_synthetic(
    n_samples: int = 200,
    n_action: int = 3,
    n_constraints: int = 1,
    *,
    n_state: int = 2,
    state_dependent: bool = False,
    variation: float = 0.5,
    random_state=None,
) -> ConstrainedDataset:
    """Random data u = A(x)ᵀ b + N(x) π with orthonormal constraint rows.

    Parameters
    ----------
    n_samples : int, default=200
    n_action : int, default=3
        Q, at least 2.
    n_constraints : int, default=1
        S, from 0 to Q − 1.
    n_state : int, default=2
        States are uniform in (−1, 1)^n_state.
    state_dependent : bool, default=False
        Angles of each row vary linearly with x (slope scale ``variation``).
    variation : float, default=0.5
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    ConstrainedDataset
        b and π are standard normal per sample, so u_ts spans the constrained space and
        u_ns the null space.
    """
    if not 2 <= n_action:
        raise ValueError(f"n_action must be at least 2; got {n_action}.")
    if not 0 <= n_constraints < n_action:
        raise ValueError(
            f"n_constraints must be in [0, {n_action - 1}] for n_action={n_action}; "
            f"got {n_constraints}."
        )
    if n_samples < 1:
        raise ValueError(f"n_samples must be positive; got {n_samples}.")
    rng = make_rng(random_state, stream="data")
    X = rng.uniform(-1.0, 1.0, (n_samples, n_state))
    rows = np.zeros((n_samples, 0, n_action))
    offsets = rng.uniform(0.3, np.pi - 0.3, (n_constraints, n_action - 1))
    slopes = (
        variation * rng.standard_normal((n_constraints, n_action - 1, n_state))
        if state_dependent
        else np.zeros((n_constraints, n_action - 1, n_state))
    )
    for s in range(n_constraints):
        theta = offsets[s] + X @ slopes[s].T
        alpha = orthogonalise(unit_vector(theta), None, rows).alpha
        rows = np.concatenate([rows, alpha[:, None, :]], axis=1)
    b = rng.standard_normal((n_samples, n_constraints))
    Pi = rng.standard_normal((n_samples, n_action))
    N = null_space_projection(rows, orthonormal_rows=True)
    U_ts = np.einsum("nsq,ns->nq", rows, b)
    U_ns = np.einsum("nqr,nr->nq", N, Pi)
    return ConstrainedDataset(
        X=X,
        U=U_ts + U_ns,
        U_ts=U_ts,
        U_ns=U_ns,
        Pi=Pi,
        A=rows,
        b=b,
        N=N,
        trajectory=np.arange(n_samples),
        info={"offsets": offsets, "slopes": slopes, "state_dependent": state_dependent},
    )
